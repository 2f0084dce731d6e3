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
int run_mesh_command(const MeshOptions& o, std::ostream& out, std::ostream& err);

}  // namespace app
