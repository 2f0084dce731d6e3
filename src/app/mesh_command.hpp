#pragma once
// rbcflow mesh (interface.md): builds a membrane mesh, prints one JSON object with its counts,
// volume, area and reduced volume, and writes it as a .vtp file if asked.
#include <iosfwd>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace app {

struct MeshOptions {
  std::string shape;
  double diameter = 0.0;
  int subdivisions = -1;
  std::vector<double> axis = {1.0, 0.0, 0.0};  // the biconcave disk's thin axis
  std::string out;                             // .vtp file; empty: none
};

// Adds the `mesh` subcommand to cli; its options are stored into o when cli parses.
CLI::App* add_mesh_command(CLI::App& cli, MeshOptions& o);

// Exit 0, or 2 with one line on err that names the bad option, its value and what is allowed.
// writes_files: whether this process writes o.out. Under mpirun every rank runs the command and
// rank 0 alone writes (every rank writing the one file through the same temporary file made
// the others' renames fail, exit 2, about one run in two on 4 ranks).
int run_mesh_command(const MeshOptions& o, std::ostream& out, std::ostream& err,
                     bool writes_files = true);

}  // namespace app
