#include "app/cli.hpp"

#include <omp.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>

#include "app/bench.hpp"
#include "app/mesh_command.hpp"
#include "app/progress.hpp"
#include "app/simulation.hpp"
#include "app/sweep.hpp"
#include "app/version.hpp"
#include "fluid/analytic.hpp"
#include "fluid/stability.hpp"
#include "io/csv.hpp"
#include "io/files.hpp"
#include "membrane/mesh.hpp"
#include "membrane/shape.hpp"
#include "perf/machine.hpp"

namespace app {

namespace {

struct Options {
  std::string case_file;
  std::string out;
  std::vector<std::string> sets;
  long steps = -1;
  int threads = -1;
  bool quiet = false;
  std::string restart;
};

// An integer option's check: one line naming the value and what is allowed. (CLI11's
// PositiveNumber said "Value 0 not in range 0.000000 to 1797...", a 300-digit bound.)
CLI::Validator integer_at_least(long least, const std::string& name) {
  return CLI::Validator(
      [least](std::string& text) -> std::string {
        long v = 0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, v);
        if (ec == std::errc() && ptr == end && v >= least) return "";
        return "'" + text + "': allowed is an integer >= " + std::to_string(least);
      },
      name);
}

// The case from the file (or, with --restart and no file, the checkpoint's case; else the
// built-in default), with --set, --steps, --threads, --out.
io::Case load(const Options& o, const io::Checkpoint* restart = nullptr) {
  std::vector<std::string> overrides = o.sets;
  if (o.steps >= 0) overrides.push_back("run.steps=" + std::to_string(o.steps));
  if (o.threads >= 0) overrides.push_back("run.threads=" + std::to_string(o.threads));
  io::Case c = !o.case_file.empty() ? io::load_case(o.case_file, overrides)
               : restart            ? io::parse_case(restart->text("case"), o.restart, overrides)
                                    : io::builtin_case_with(overrides);
  if (!o.out.empty()) c.output.directory = o.out;
  return c;
}

// The checkpoint of --restart, checked against the case: same physics, steps left to run.
io::Checkpoint load_restart(const Options& o) {
  io::Checkpoint cp;
  try {
    cp = io::read_checkpoint(o.restart);
  } catch (const io::CheckpointError& e) {
    throw io::InputError(std::string("option --restart: ") + e.what());
  }
  return cp;
}

void check_restart(const io::Case& c, const io::Checkpoint& cp, const std::string& file) {
  const io::Case saved = io::parse_case(cp.text("case"), file);
  if (!same_physics(c, saved)) {
    throw io::InputError("option --restart '" + file +
                         "': the checkpoint was written for another case (only [run] and "
                         "[output] may change on a restart)");
  }
  if (cp.integer("step") >= c.run.steps) {
    throw io::InputError("option --restart '" + file + "': the checkpoint is at step " +
                         std::to_string(cp.integer("step")) + " and run.steps = " +
                         std::to_string(c.run.steps) + ": nothing left to run (raise --steps)");
  }
}

// What a box split over `ranks` MPI ranks cannot do.
void check_ranks(const io::Case& c, int ranks) {
  if (ranks > c.lattice.nx) {
    throw io::InputError("mpirun with " + std::to_string(ranks) +
                         " ranks: lattice.nx = " + std::to_string(c.lattice.nx) +
                         " gives a rank no plane; allowed are at most nx ranks");
  }
  if (c.pipe && c.pipe->flux_correction) {
    throw io::InputError("pipe.flux_correction = true: allowed only on one rank (not yet split "
                         "over MPI ranks; run without mpirun)");
  }
}

void apply_threads(const io::Case& c) {
  if (c.run.threads > 0) omp_set_num_threads(c.run.threads);
}

std::string fmt(double v, int digits = 6) {
  if (!std::isfinite(v)) return "none";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// MLUPS of the whole time step (fluid, walls and cells) of this case: the median step of 5 to 50,
// about half a second of them, after one to warm the caches.
double calibrate_mlups(Simulation& sim) {
  time_step(sim);
  const double s = perf::median_seconds([&] { time_step(sim); }, 5, 50, 0.5);
  return double(sim.fluid.box.nodes()) / s / 1e6;
}

std::string pipe_lines(const io::Case& c, const Derived& d) {
  if (!c.pipe) return "";
  const io::PipeSection& p = *c.pipe;
  std::string s = "  pipe             " + std::string(io::to_string(p.shape)) + ", " +
                  (p.shape == geometry::PipeShape::circular ? "diameter " : "side ") +
                  fmt(p.diameter) + ", axis (" + fmt(p.center[0]) + ", " + fmt(p.center[1]) + ")";
  if (p.constriction) {
    s += ", constricted to " + fmt(p.constriction->min_diameter) +
         " over x = " + fmt(p.constriction->start) + " .. " +
         fmt(p.constriction->start + 2 * p.constriction->half_length);
  }
  s += "\n  wall             " + std::to_string(d.wall.x.size()) + " points on " +
       std::to_string(d.wall.rings) + " rings, spacing " + fmt(d.wall.contour_spacing, 3) +
       " along the contour and " + fmt(d.wall.ring_spacing, 3) + " between rings, " +
       std::to_string(p.forcing_iterations) + " forcing iterations";
  if (p.flux_correction) {
    const double zeta = fluid::flux_correction_bulk_viscosity(io::filling_viscosity(c));
    s += ", flux correction" +
         (zeta > 0 ? " with bulk viscosity " + fmt(zeta, 4) + " (the viscosity is below 1/12)"
                   : std::string());
  }
  s += "\n";
  return s;
}

// The cells: size, confinement, capillary and Reynolds numbers at U_max, and, in a constricted
// pipe, the steps the first cell needs to pass the constriction.
std::string cell_lines(const io::Case& c, const Derived& d, double mlups) {
  if (c.cells.empty()) return "";
  std::string s;
  const io::Case sc = io::scaled(c);
  if (c.similarity.factor != 1.0) s += "  " + similarity_line(c) + "\n";
  for (std::size_t k = 0; k < c.cells.size(); ++k) {
    const io::CellSection& cell = sc.cells[k];
    const int vertices = membrane::octahedron_sphere(cell.subdivisions).vertex_count();
    s += "  cell " + std::to_string(k) + "           " +
         std::string(membrane::to_string(cell.shape)) + ", D0 " + fmt(cell.diameter) + ", " +
         std::to_string(vertices) + " vertices, at (" + fmt(cell.center[0]) + ", " +
         fmt(cell.center[1]) + ", " + fmt(cell.center[2]) +
         "); D0/D = " + fmt(cell.diameter / d.width, 4) +
         ", Ca = mu_A U_max D0^2 / K = " + fmt(capillary_number(sc, k, d.u_max), 4) +
         ", Re = U_max D0 / mu_B = " + fmt(d.u_max * cell.diameter / c.fluid.viscosity_inner, 4) +
         ", viscosity ratio mu_B/mu_A = " +
         fmt(c.fluid.viscosity_inner / c.fluid.viscosity_outer, 4) + "\n";
  }
  if (c.pipe && c.pipe->constriction) {
    // The constriction carries most of the pressure drop: the flow is far below the straight
    // pipe's U_max. Lubrication theory with Sampson's entrance resistance (fluid/analytic.hpp)
    // gives Q, and with it the centreline speed of the wide section, which the cell roughly
    // keeps there (faster in the throat: the estimate errs on the long side).
    const geometry::Pipe pipe = io::make_pipe(sc);
    const double q =
        fluid::constriction_flow_rate(pipe, sc.fluid.pressure_drop, c.fluid.viscosity_outer);
    geometry::Pipe wide = pipe;  // the section without the constriction
    wide.constriction.reset();
    const double u_wide =
        q * fluid::pipe_centreline(wide, 1, 1) / fluid::pipe_flow_rate(wide, 1, 1);
    const io::ConstrictionSection& k = *c.pipe->constriction;
    const double end = k.start + 2 * k.half_length + sc.cells[0].diameter;
    const double steps = (end - sc.cells[0].center[0]) / u_wide;
    s += "  passage          Stokes flow (lubrication and Sampson's entrance): Q = " + fmt(q, 3) +
         ", centreline " + fmt(u_wide, 3) + " in the wide section (" + fmt(u_wide / d.u_max, 3) +
         " U_max); cell 0 from x = " + fmt(sc.cells[0].center[0]) + " to x = " + fmt(end) +
         " (one D0 past the constriction) in about " + fmt(steps, 3) +
         " steps, t* = " + fmt(steps * d.u_max / d.length, 3) + ", " +
         fmt(d.nodes * steps / (mlups * 1e6) / 60, 3) + " min here\n";
  }
  return s;
}

// With [units]: the lattice's spacing and step in physical units, U_max and the run's length.
std::string units_lines(const io::Case& c, const Derived& d) {
  const std::optional<PhysicalScale> u = physical_scale(c);
  if (!u) return "";
  return "  units            dx = " + fmt(u->dx_um, 4) + " um (D~0 = " +
         fmt(c.units->cell_diameter_um, 4) + " um), dt = " + fmt(u->dt_ms * 1e3, 4) +
         " us per step" + (c.similarity.factor != 1.0 ? " (similarity factor included)" : "") +
         ", U_max = " + fmt(d.u_max * u->velocity_mm_s, 4) + " mm/s, the run = " +
         fmt(double(c.run.steps) * u->dt_ms, 4) + " ms of flow\n";
}

int check(const io::Case& c, const std::string& label, std::ostream& out) {
  apply_threads(c);
  Simulation sim = make_simulation(c);
  const Derived d = derive(c, sim.fluid.box);
  const double mlups = calibrate_mlups(sim);
  const double seconds = d.nodes * double(c.run.steps) / (mlups * 1e6);
  const auto face = [](io::BoxFace f) { return std::string(io::to_string(f)); };
  out << "case " << label << ": valid\n"
      << "  lattice          " << c.lattice.nx << " x " << c.lattice.ny << " x " << c.lattice.nz
      << " = " << fmt(d.nodes, 12) << " nodes (" << fmt(d.fluid_nodes, 12)
      << " carry flow), memory " << fmt(d.memory_bytes / 1048576.0, 4) << " MiB ("
      << fmt(memory_per_node(), 4) << " bytes per node)\n"
      << "  boundaries       x periodic with pressure drop, y " << face(c.boundary.y) << ", z "
      << face(c.boundary.z) << "\n"
      << "  phase field      phi_min = " << fmt(d.coexistence.phi_min, 5)
      << ", phi_max = " << fmt(d.coexistence.phi_max, 5)
      << " (Maxwell construction for a = " << fmt(c.phase_field.a)
      << ", b = " << fmt(c.phase_field.b) << ", T = " << fmt(c.phase_field.temperature) << ")\n"
      << "  viscosity        outer " << fmt(c.fluid.viscosity_outer) << ", inner "
      << fmt(c.fluid.viscosity_inner) << ", membrane " << fmt(c.fluid.viscosity_membrane)
      << " (stable up to " << fmt(fluid::max_stable_viscosity) << ")\n"
      << "  drive            G = pressure_drop/nx + body_force_x = " << fmt(d.pressure_gradient)
      << "\n"
      << (c.pipe ? "  inlet section    analytic centreline velocity U_max = "
                 : "  channel          analytic centreline velocity U_max = ")
      << fmt(d.u_max) << " (outer viscosity), width " << fmt(d.width) << "\n"
      << pipe_lines(c, d) << cell_lines(c, d, mlups) << units_lines(c, d)
      << "  run              " << c.run.steps
      << " steps, t* = " << fmt(double(c.run.steps) * d.u_max / d.length) << " at the end; about "
      << fmt(seconds, 3) << " s here at " << fmt(mlups, 3) << " MLUPS with "
      << omp_get_max_threads() << " threads\n";
  return exit_ok;
}

}  // namespace

int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
            fluid::Exchange* exchange) {
  CLI::App cli{"rbcflow: lattice Boltzmann simulation of red blood cells in pipe flow"};
  cli.set_version_flag("--version", std::string("rbcflow ") + version);
  cli.require_subcommand(1);
  Options o;

  CLI::App* run_cmd =
      cli.add_subcommand("run", "run a case (without CASE: the built-in default case)");
  run_cmd->add_option("case", o.case_file, "case file (TOML)")->check(CLI::ExistingFile);
  run_cmd->add_option("--out", o.out, "output directory (default: output.directory)");
  run_cmd->add_option("--set", o.sets, "override a case key, e.g. fluid.pressure_drop=1e-5")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);  // one value per --set: a case file after it stays the case
  run_cmd->add_option("--steps", o.steps, "number of time steps (run.steps)")
      ->check(integer_at_least(1, "POSITIVE"));
  run_cmd->add_option("--threads", o.threads, "OpenMP threads, 0 = all cores (run.threads)")
      ->check(integer_at_least(0, "NONNEGATIVE"));
  run_cmd
      ->add_option("--restart", o.restart,
                   "continue exactly from a checkpoint (without CASE: the checkpoint's case)")
      ->check(CLI::ExistingFile);
  run_cmd->add_flag("--quiet,-q", o.quiet, "no log and no progress line");

  CLI::App* check_cmd = cli.add_subcommand("check", "validate a case and print what it derives");
  check_cmd->add_option("case", o.case_file, "case file (TOML; without it: the built-in default)")
      ->check(CLI::ExistingFile);
  check_cmd->add_option("--set", o.sets, "override a case key")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);

  SweepOptions sweep_options;
  CLI::App* sweep_cmd = cli.add_subcommand(
      "sweep", "one run per value of a case key, each in its own folder, and sweep.csv");
  sweep_cmd->add_option("case", sweep_options.case_file, "case file (TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  sweep_cmd->add_option("--param", sweep_options.param, "the key and its values")
      ->type_name("KEY=V1,V2,...")
      ->required();
  sweep_cmd->add_option("--set", sweep_options.sets, "override a case key in every run")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  sweep_cmd->add_option("--out", sweep_options.out, "folder of the runs (default: output.directory)");
  sweep_cmd->add_option("--jobs", sweep_options.jobs, "runs at once (default 1)")
      ->check(integer_at_least(1, "POSITIVE"));
  sweep_cmd
      ->add_option("--threads", sweep_options.threads,
                   "OpenMP threads of all runs together, 0 = all cores (divided among the jobs)")
      ->check(integer_at_least(0, "NONNEGATIVE"));
  sweep_cmd->add_option("--steps", sweep_options.steps, "time steps of every run (run.steps)")
      ->check(integer_at_least(1, "POSITIVE"));

  MeshOptions mesh_options;
  CLI::App* mesh_cmd = add_mesh_command(cli, mesh_options);

  BenchOptions bench_options;
  std::string bench_size = "128,64,64";
  int bench_threads = 0;
  CLI::App* bench_cmd = cli.add_subcommand(
      "bench", "time the phases of a step against this machine's bandwidth and FMA peak");
  bench_cmd->add_option("--size", bench_size, "box NX,NY,NZ (default 128,64,64)")
      ->type_name("NX,NY,NZ");
  bench_cmd->add_option("--steps", bench_options.steps, "steps per phase (default 20)")
      ->check(integer_at_least(1, "POSITIVE"));
  bench_cmd->add_option("--threads", bench_threads, "OpenMP threads, 0 = all cores")
      ->check(integer_at_least(0, "NONNEGATIVE"));

  if (!args.empty() && !args[0].empty() && args[0][0] != '-' && args[0] != "run" &&
      args[0] != "check" && args[0] != "mesh" && args[0] != "bench" && args[0] != "sweep") {
    err << "rbcflow: unknown command '" << args[0]
        << "': allowed are run, check, sweep, mesh, bench (see rbcflow --help)\n";
    return exit_bad_input;
  }
  std::vector<std::string> argv_store = {"rbcflow"};
  argv_store.insert(argv_store.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_store)
    argv.push_back(a.data());
  try {
    cli.parse(int(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return cli.exit(e, out, err);  // --help, --version
    std::string msg = e.what();
    for (char& ch : msg)
      if (ch == '\n') ch = ' ';
    err << "rbcflow: " << msg << " (see rbcflow --help)\n";
    return exit_bad_input;
  }

  if (mesh_cmd->parsed())
    return run_mesh_command(mesh_options, out, err, !exchange || exchange->rank() == 0);
  // Under mpirun every rank runs the command: a sweep's runs are processes of their own (each
  // rank ran the whole sweep into the same folders, its runs failed to start MPI, and the ranks
  // hung), and a bench times one process.
  if (exchange && (sweep_cmd->parsed() || bench_cmd->parsed())) {
    err << "rbcflow: " << (sweep_cmd->parsed() ? "sweep" : "bench") << " under mpirun with "
        << exchange->ranks() << " ranks: allowed only on one rank (run it without mpirun"
        << (sweep_cmd->parsed() ? "; --jobs runs several of its cases at once" : "") << ")\n";
    return exit_bad_input;
  }
  if (bench_cmd->parsed()) {
    int n[3] = {0, 0, 0};
    char tail = 0;
    if (std::sscanf(bench_size.c_str(), "%d,%d,%d%c", &n[0], &n[1], &n[2], &tail) != 3 ||
        n[0] < 16 || n[1] < 24 || n[2] < 24 || n[0] > 4096 || n[1] > 4096 || n[2] > 4096) {
      err << "rbcflow: option --size '" << bench_size
          << "': allowed are three integers NX,NY,NZ with 16 <= NX <= 4096 and "
             "24 <= NY, NZ <= 4096\n";
      return exit_bad_input;
    }
    bench_options.nx = n[0];
    bench_options.ny = n[1];
    bench_options.nz = n[2];
    if (bench_threads > 0) omp_set_num_threads(bench_threads);
    run_bench(bench_options, out);
    return exit_ok;
  }
  try {
    if (sweep_cmd->parsed()) return run_sweep(sweep_options, out, err);
    RunOptions ro;
    if (!o.restart.empty()) {
      ro.restart = load_restart(o);
      ro.restart_file = o.restart;
    }
    const io::Case c = load(o, ro.restart ? &*ro.restart : nullptr);
    if (check_cmd->parsed())
      return check(c, o.case_file.empty() ? "built-in default" : o.case_file, out);
    if (ro.restart) check_restart(c, *ro.restart, o.restart);
    if (exchange) check_ranks(c, exchange->ranks());
    ro.exchange = exchange;
    apply_threads(c);
    ro.out_dir = c.output.directory;
    ro.quiet = o.quiet;
    ro.progress = stderr_is_terminal();
    if (!o.case_file.empty())
      ro.case_label = "case " + o.case_file;
    else if (ro.restart)
      ro.case_label = "no case given: the case saved in the checkpoint " + o.restart;
    else
      ro.case_label =
          "no case given: running the built-in default case, the paper's constricted circular "
          "pipe with one cell at half resolution, similarity factor 20 (README: The default case)";
    return run(c, ro, out, err);
  } catch (const io::InputError& e) {
    err << "rbcflow: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const io::CheckpointError& e) {
    err << "rbcflow: option --restart: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const io::OutputError& e) {
    err << "rbcflow: " << e.what() << "\n";
    return exit_failed;
  } catch (const std::exception& e) {  // nothing should get here; if it does, say so
    err << "rbcflow: internal error: " << e.what() << "\n";
    return exit_failed;
  }
}

}  // namespace app
