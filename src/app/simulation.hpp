#pragma once
// Setting up a case and running its time loop.
#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>

#include "fluid/two_phase.hpp"
#include "fluid/walls.hpp"
#include "io/case.hpp"

namespace app {

// Numbers derived from a case without running it (rbcflow check, summary.json).
struct Derived {
  fluid::Coexistence coexistence;
  double pressure_gradient;  // G = dp/nx + body_force_x
  double u_max;        // analytic centreline velocity of the channel or the pipe's inlet section
                       // (NaN: no walls)
  double width;        // the channel width or pipe diameter used for t*
  double nodes;        // all nodes of the box
  double fluid_nodes;  // those that carry flow
  double memory_bytes;
  geometry::WallPoints wall;  // empty without a pipe
};
// box: the case's box with its dead nodes (as make_simulation builds it).
Derived derive(const io::Case& c, const fluid::Box& box);
double memory_per_node();

// What the time loop advances: the fluid and, with a pipe, its immersed wall.
struct Simulation {
  fluid::Fluid fluid;
  std::optional<fluid::WallForcing> walls;
};
Simulation make_simulation(const io::Case& c);
// One time step, in the order of model.md §5 (cells join this list in a later part).
void time_step(Simulation& s);

fluid::Fluid make_fluid(const io::Case& c);
// Initial phi from [phase_field] initial (fluid::interface_profile for the two-layer starts).
void initialise_phase(const io::Case& c, fluid::Fluid& fl);

struct RunOptions {
  std::filesystem::path out_dir;
  bool quiet = false;
  bool progress = false;
  std::string case_label;  // where the case came from, for the log
};

// Runs the case into out_dir; returns the exit code (0 done, 1 failed). Log lines go to log.
int run(const io::Case& c, const RunOptions& opt, std::ostream& log, std::ostream& err);

}  // namespace app
