#pragma once
// Setting up a case and running its time loop.
#include <filesystem>
#include <iosfwd>
#include <string>

#include "fluid/two_phase.hpp"
#include "io/case.hpp"

namespace app {

// Numbers derived from a case without running it (rbcflow check, summary.json).
struct Derived {
  fluid::Coexistence coexistence;
  double pressure_gradient;  // G = dp/nx + body_force_x
  double u_max;              // analytic centreline velocity of the channel (NaN: no walls)
  double width;              // the channel width used for t*
  double nodes;
  double memory_bytes;
};
Derived derive(const io::Case& c);
double memory_per_node();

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
