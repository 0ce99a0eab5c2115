// GoogleTest main for the tests run under mpirun: MPI is initialised around the tests and
// every rank returns the worst result of all ranks, so a failure on any rank fails the test
// and a skip on any rank (with no failure) exits 77, which ctest reports as skipped.
#include "tests/test_exit_code.hpp"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = rheodem::test::mpi_exit_code(RUN_ALL_TESTS());
  MPI_Finalize();
  return rc;
}
