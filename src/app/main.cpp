#include <iostream>
#include <string>
#include <vector>

#include "app/cli.hpp"
#ifdef RBCFLOW_HAVE_MPI
#include "parallel/mpi_exchange.hpp"
#endif

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
#ifdef RBCFLOW_HAVE_MPI
  // Under mpirun every rank runs the same command; rank 0 alone prints and writes files.
  parallel::Session mpi(argc, argv);
  if (mpi.rank() != 0) {
    std::ostream null(nullptr);
    return app::run_cli(args, null, null, mpi.exchange());
  }
  return app::run_cli(args, std::cout, std::cerr, mpi.exchange());
#else
  return app::run_cli(args, std::cout, std::cerr);
#endif
}
