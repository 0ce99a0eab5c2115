// Checkpoint/restart of the live coarse-graining observer (cg::Observer::save / load).
//
// Keys, for a definition named NAME (all identical on every rank):
//   cg.NAME.evaluations                           evaluations so far (number)
//   cg.NAME.current.meta / .mean / .m2           the running accumulator (arrays)
//   cg.NAME.windows                               windows kept (number; 0 unless keep_written_windows)
//   cg.NAME.window.KKKK.meta / .mean / .m2        each kept window as it was written
// meta = samples, first_step, last_step, first_time, last_time, windows_written, box_sum (3),
// then for kept windows the cell it was written with (PeriodicCell::State, 12 numbers).
// Steps are stored as doubles: exact up to 2^53.
#include <cstdio>
#include <string>

#include "analysis/cg/cg.hpp"
#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_file.hpp"

namespace rheodem::cg {

namespace {

// (Format version 1 held one more cell value; read_checkpoint converts it: checkpoint.hpp.)
constexpr std::size_t kStateMeta = 9, kCellMeta = 11;

std::vector<double> pack_state(const State& s) {
  return {static_cast<double>(s.samples), static_cast<double>(s.first_step), static_cast<double>(s.last_step),
          s.first_time, s.last_time, static_cast<double>(s.windows_written), s.box_sum.x, s.box_sum.y, s.box_sum.z};
}

void pack_cell(const PeriodicCell::State& c, std::vector<double>& out) {
  for (double v : {c.length.x, c.length.y, c.length.z, double(c.periodic[0]), double(c.periodic[1]),
                   double(c.periodic[2]), double(c.lees_edwards), c.shear_rate, c.offset_at_build, c.drift,
                   c.wedge_opening})
    out.push_back(v);
}

PeriodicCell::State unpack_cell(const double* v) {
  PeriodicCell::State c;
  c.length = {v[0], v[1], v[2]};
  c.periodic = {v[3] != 0, v[4] != 0, v[5] != 0};
  c.lees_edwards = v[6] != 0;
  c.shear_rate = v[7];
  c.offset_at_build = v[8];
  c.drift = v[9];
  c.wedge_opening = v[10];
  return c;
}

void save_state(const State& s, const std::string& key, std::vector<double> meta, CheckpointExtras& x) {
  x.arrays[key + ".meta"] = std::move(meta);
  x.arrays[key + ".mean"] = s.mean;
  x.arrays[key + ".m2"] = s.m2;
}

// The accumulator under `key`; its arrays must fit `values` (nodes x snapshot components).
State load_state(const CheckpointExtras& x, const std::string& key, std::size_t meta_size, std::size_t values) {
  const std::vector<double>& m = x.array(key + ".meta");
  if (m.size() != meta_size) throw CheckpointError("checkpoint: '" + key + ".meta' has a bad length");
  State s;
  s.samples = static_cast<long>(m[0]);
  s.first_step = static_cast<long>(m[1]);
  s.last_step = static_cast<long>(m[2]);
  s.first_time = m[3];
  s.last_time = m[4];
  s.windows_written = static_cast<long>(m[5]);
  s.box_sum = {m[6], m[7], m[8]};
  s.mean = x.array(key + ".mean");
  s.m2 = x.array(key + ".m2");
  const std::size_t expected = s.samples > 0 ? values : 0;
  if (s.samples < 0 || s.windows_written < 0 || s.mean.size() != expected || s.m2.size() != expected)
    throw CheckpointError("checkpoint: the coarse-graining accumulator '" + key + "' does not fit its grid (" +
                          std::to_string(s.mean.size()) + " values, expected " + std::to_string(expected) + ")");
  return s;
}

std::string window_key(const std::string& prefix, std::size_t k) {
  char digits[16];
  std::snprintf(digits, sizeof digits, "%04zu", k);
  return prefix + "window." + digits;
}

}  // namespace

void save_accumulator(const CoarseGraining& g, const std::string& key, CheckpointExtras& x) {
  save_state(g.state(), key, pack_state(g.state()), x);
}

void load_accumulator(CoarseGraining& g, const std::string& key, const CheckpointExtras& x) {
  g.restore(load_state(x, key, kStateMeta, g.accumulator_size()));
}

void Observer::save(CheckpointExtras& x) const {
  const std::string prefix = "cg." + cg_.definition().name + ".";
  x.numbers[prefix + "evaluations"] = static_cast<double>(evaluations_);
  save_accumulator(cg_, prefix + "current", x);
  x.numbers[prefix + "windows"] = static_cast<double>(written_.size());
  for (std::size_t k = 0; k < written_.size(); ++k) {
    std::vector<double> meta = pack_state(written_[k].state);
    pack_cell(written_[k].cell, meta);
    save_state(written_[k].state, window_key(prefix, k), std::move(meta), x);
  }
}

void Observer::load(const CheckpointExtras& x) {
  const std::string prefix = "cg." + cg_.definition().name + ".";
  const std::size_t values = cg_.accumulator_size();
  evaluations_ = static_cast<long>(x.number(prefix + "evaluations"));
  // seconds_ stays this process's: it is reported as a fraction of this process's shear phase.
  const double windows = x.number(prefix + "windows");
  if (!(windows >= 0 && windows < 1e7)) throw CheckpointError("checkpoint: '" + prefix + "windows' is out of range");
  written_.clear();
  for (std::size_t k = 0; k < static_cast<std::size_t>(windows); ++k) {
    const std::string key = window_key(prefix, k);
    const State s = load_state(x, key, kStateMeta + kCellMeta, values);
    written_.push_back({s, unpack_cell(x.array(key + ".meta").data() + kStateMeta)});
    // Rewritten into the new output file exactly as the interrupted run wrote it.
    cg_.restore(s);
    if (file_) cg_.write(*file_, PeriodicCell::from_state(written_.back().cell));
  }
  load_accumulator(cg_, prefix + "current", x);
}

}  // namespace rheodem::cg
