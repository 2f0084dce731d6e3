#pragma once
// The command line of interface.md: rbcflow run | check | mesh, --help, --version.
#include <iosfwd>
#include <string>
#include <vector>

namespace fluid {
class Exchange;
}

namespace app {

// Exit codes: 0 success, 1 the run failed (instability, I/O), 2 bad input.
inline constexpr int exit_ok = 0, exit_failed = 1, exit_bad_input = 2;

// args excludes the program name. Output and messages go to out and err. exchange: the MPI
// ranks that share `run` (nullptr: one process; check, mesh and bench never split the box).
int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
            fluid::Exchange* exchange = nullptr);

}  // namespace app
