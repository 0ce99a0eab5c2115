// GoogleTest main for the serial test programs: as gtest_main, but a skipped test makes the
// program exit 77, which ctest reports as skipped (tests/test_exit_code.hpp).
#include "tests/test_exit_code.hpp"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return rheodem::test::exit_code(RUN_ALL_TESTS());
}
