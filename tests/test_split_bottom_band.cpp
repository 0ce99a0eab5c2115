// Band formation in the split-bottom cell, short enough for ctest: the coarse scene
// (cases/split_bottom/coarse.toml, d = 3.3 mm) filled to a looser kinetic-energy tolerance and
// rotated for 0.8 s, the band fitted on the (r, z) CG fields averaged over 0.4-0.8 s. The band
// must form away from the walls, between the inner cylinder and the split, with its
// mid-height centre near the default scene's (docs/split_bottom.md: R_c = 73.7 mm at
// mid-height for d = 2.2 mm; the coarse grains and R_i = 20 mm put the coarse band 2-5 mm
// further in, 69-71.4 mm in the runs there and here). tests/split_bottom_band.sh is the longer
// check on 1 and 2 ranks.
#include <gtest/gtest.h>

#include <cstdio>

#include "cases/split_bottom/split_bottom.hpp"
#include "core/config.hpp"

using namespace rheodem;

namespace {

constexpr double kDefaultSceneMidHeightCentre = 0.0737;  // m, cases/split_bottom/default.toml
constexpr double kCentreRange = 0.008;                   // m: 2.4 coarse grain diameters

}  // namespace

TEST(SplitBottomBand, CoarseCellFormsABandBetweenTheInnerWallAndTheSplit) {
  Config cfg = Config::from_file(std::string(RHEODEM_SOURCE_DIR) + "/cases/split_bottom/coarse.toml",
                                 {"run.time=0.8", "measure.start_time=0.4", "fill.kinetic_energy_tolerance=1e-3",
                                  "output.quiet=true"});
  const SplitBottomConfig c = read_split_bottom_config(cfg);
  const SplitBottomResult r = run_split_bottom(c, nullptr, Domain{}, RunOptions{});
  std::printf("N = %lld + %lld walls (%ld at the end), settled H = %.4f m; surface z = %.4f: R_c = %.4f +- %.4f m, "
              "W = %.4f m; mid-height z = %.4f: R_c = %.4f +- %.4f m, W = %.4f m; %ld + %ld steps\n",
              static_cast<long long>(r.grains), static_cast<long long>(r.wall_particles), r.final_count,
              r.settled_height, r.surface.z, r.surface.centre, r.surface.centre_err, r.surface.width, r.mid_height.z,
              r.mid_height.centre, r.mid_height.centre_err, r.mid_height.width, r.fill_steps, r.rotation_steps);
  EXPECT_EQ(r.final_count, r.grains + r.wall_particles) << "particles lost or duplicated";
  ASSERT_TRUE(r.surface.ok && r.mid_height.ok) << "the erf fits of the band failed";
  for (const BandFit* b : {&r.surface, &r.mid_height}) {
    EXPECT_GT(b->centre, c.inner_radius) << "z = " << b->z;
    EXPECT_LT(b->centre, c.split_radius) << "z = " << b->z;
  }
  EXPECT_NEAR(r.mid_height.centre, kDefaultSceneMidHeightCentre, kCentreRange);
  // The band moves inwards from the split as it rises (docs/split_bottom.md).
  EXPECT_LT(r.surface.centre, r.mid_height.centre + 3 * r.mid_height.centre_err);
}
