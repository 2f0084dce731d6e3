#pragma once
// Setting up a case and running its time loop.
#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>

#include "coupling/coupling.hpp"
#include "fluid/two_phase.hpp"
#include "fluid/walls.hpp"
#include "io/case.hpp"
#include "io/checkpoint.hpp"

namespace app {

// Numbers derived from a case without running it (rbcflow check, summary.json), after the
// similarity scaling.
struct Derived {
  fluid::Coexistence coexistence;
  double pressure_gradient;  // G = dp/nx + body_force_x
  double u_max;        // analytic centreline velocity of the channel or the pipe's inlet section
                       // (NaN: no walls)
  double width;        // the channel width or pipe diameter
  double length;       // D0 of the first cell for t* (model.md §6), else the width
  double nodes;        // all nodes of the box
  double fluid_nodes;  // those that carry flow
  double memory_bytes;
  geometry::WallPoints wall;  // empty without a pipe
};
// box: the case's box with its dead nodes (as make_simulation builds it).
Derived derive(const io::Case& c, const fluid::Box& box);
double memory_per_node();

// What the time loop advances: the fluid, with a pipe its immersed wall, and the cells.
struct Simulation {
  fluid::Fluid fluid;
  std::optional<fluid::WallForcing> walls;
  coupling::Membranes membranes;
  long step = 0;
  // With coupling.volume_correction: the largest change of a vertex velocity it made in the
  // last step (coupling::conserve_volume), lattice units per step.
  double volume_correction = 0;
};
// The case as given; the similarity factor is applied here (io::scaled). With an exchange of
// more than one rank, this rank's slab of the box split along x (lattice::split_x): the cells on
// every rank, the wall points that reach the slab.
Simulation make_simulation(const io::Case& c, fluid::Exchange* exchange = nullptr);
// One time step, in the order of model.md §5.
// Seconds spent in each phase of time_step, summed over the steps it was passed to.
struct StepTimes {
  double fluid = 0;  // Eqs. 5-16 (fluid::step)
  double walls = 0;  // the pipe's multi-direct forcing, Eqs. 17-24
  double cells = 0;  // membrane forces (Eq. 3), spreading, interpolation, moving the vertices
};
void time_step(Simulation& s, StepTimes* times = nullptr);

// The case's box with its dead nodes: the whole box, or this rank's slab of it.
fluid::Box make_box(const io::Case& c, fluid::Exchange* exchange = nullptr);
fluid::Fluid make_fluid(const io::Case& c, fluid::Exchange* exchange = nullptr);
// Initial phi from [phase_field] initial (fluid::interface_profile for the two-layer starts).
void initialise_phase(const io::Case& c, fluid::Fluid& fl);

// The state a checkpoint holds (the fields of the whole box, the vertices, the step) and back.
// restore throws io::CheckpointError if the checkpoint does not fit the simulation (box size,
// vertex counts); a slab takes its planes, so a checkpoint serves any number of ranks. save_state
// with the whole box's fields `now` (gathered on rank 0 when the box is split).
void save_state(const Simulation& s, io::Checkpoint& cp);
void save_state(const Simulation& s, const fluid::Box& whole, const fluid::Fields& now,
                io::Checkpoint& cp);
void restore_state(const io::Checkpoint& cp, Simulation& s);

// The physics of two cases agree: everything but [run] and [output].
bool same_physics(const io::Case& a, const io::Case& b);

struct RunOptions {
  std::filesystem::path out_dir;
  bool quiet = false;
  bool progress = false;
  std::string case_label;                 // where the case came from, for the log
  std::optional<io::Checkpoint> restart;  // continue from this checkpoint
  std::filesystem::path restart_file;     // its file (the series beside it seeds another --out)
  fluid::Exchange* exchange = nullptr;    // MPI ranks sharing the run (nullptr: one process)
};

// Runs the case into out_dir; returns the exit code (0 done, 1 failed or interrupted). Log
// lines go to log. With an exchange every rank calls it; rank 0 writes every file. SIGINT and SIGTERM stop the run after the current step with a checkpoint.
int run(const io::Case& c, const RunOptions& opt, std::ostream& log, std::ostream& err);

// Lattice to physical units by the case's [units] (model.md §6), for the run as scaled: a step
// of a run with similarity factor s stands for s steps of the case's own flow, and its velocities
// for 1/s of theirs. Empty without [units].
struct PhysicalScale {
  double dx_um;          // the lattice spacing, D~0 / D0
  double dt_ms;          // the physical time of one step of the run (s mu_A dx~^2 / nu~)
  double velocity_mm_s;  // one lattice velocity of the run, dx~ / dt~
};
std::optional<PhysicalScale> physical_scale(const io::Case& given);

// Ca = mu_A U_max D0^2 / K^l of a cell of the scaled case (model.md §7).
double capillary_number(const io::Case& scaled_case, std::size_t cell, double u_max);
// One line that says what the similarity factor of the case changes.
std::string similarity_line(const io::Case& c);

// The name of the checkpoint file in an output folder.
inline constexpr const char* checkpoint_name = "checkpoint.bin";

}  // namespace app
