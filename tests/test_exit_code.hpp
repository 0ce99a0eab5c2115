#pragma once
// The exit code of a GoogleTest program, as ctest reads it: 0 when every test ran and passed,
// 1 when one failed, and 77 (SKIP_RETURN_CODE in tests/CMakeLists.txt) when none failed but one
// skipped (GTEST_SKIP: a missing precondition), so that ctest reports "skipped", not "passed".
// A failure wins over a skip. Under MPI every rank returns the verdict of all ranks.
#include <gtest/gtest.h>
#include <mpi.h>

namespace rheodem::test {

inline constexpr int kSkipReturnCode = 77;

inline int exit_code(int run_all_tests_result) {
  if (run_all_tests_result != 0) return 1;
  return ::testing::UnitTest::GetInstance()->skipped_test_count() > 0 ? kSkipReturnCode : 0;
}

// Collective over MPI_COMM_WORLD; call before MPI_Finalize.
inline int mpi_exit_code(int run_all_tests_result) {
  const int mine = exit_code(run_all_tests_result);
  int failed = mine == 1, skipped = mine == kSkipReturnCode;
  MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &skipped, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return failed ? 1 : skipped ? kSkipReturnCode : 0;
}

}  // namespace rheodem::test
