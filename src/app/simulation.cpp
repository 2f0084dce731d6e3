#include "app/simulation.hpp"

#include <omp.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <vector>

#include "app/progress.hpp"
#include "app/version.hpp"
#include "fluid/analytic.hpp"
#include "fluid/stability.hpp"
#include "geometry/pipe.hpp"
#include "io/csv.hpp"
#include "io/files.hpp"
#include "io/vtk.hpp"
#include "io/vtp.hpp"
#include "membrane/shape.hpp"

namespace app {

namespace {

fluid::Face face(io::BoxFace f) {
  return f == io::BoxFace::wall ? fluid::Face::wall : fluid::Face::periodic;
}

fluid::PhaseFieldParams phase_params(const io::Case& c) {
  return {c.phase_field.a, c.phase_field.b, c.phase_field.temperature, c.phase_field.kappa};
}

// The first node whose fields are not finite or whose speed exceeds the lattice limit.
std::string describe_bad_node(const fluid::Box& b, const fluid::Fields& now, double limit) {
  for (int z = 0; z < b.nz; ++z)
    for (int y = 0; y < b.ny; ++y)
      for (int x = 0; x < b.nx; ++x) {
        const std::size_t n = b.index(x, y, z);
        const double u = std::sqrt(now.ux[n] * now.ux[n] + now.uy[n] * now.uy[n] +
                                   now.uz[n] * now.uz[n]);
        if (!std::isfinite(u) || !std::isfinite(now.phi[n]) || !std::isfinite(now.p[n]) ||
            u > limit) {
          return "node (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                 std::to_string(z) + "): |u| = " + io::format_number(u) +
                 ", phi = " + io::format_number(now.phi[n]) +
                 ", p = " + io::format_number(now.p[n]);
        }
      }
  return "no node";
}

geometry::WallPoints wall_points(const io::Case& c) {
  return geometry::make_wall_points(io::make_pipe(c), c.pipe->points_per_ring,
                                    c.pipe->point_spacing);
}

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nullptr;
}

constexpr double speed_limit = 0.1;       // |u| beyond this is outside the low-Mach regime
// sum(phi) is conserved to round-off (model.md §2): of double, or of float fields, whose every
// store rounds phi stochastically (fluid/rounding.hpp: unbiased, so that the drift is a random
// walk; measured: docs/validation.md, single precision).
constexpr double phi_drift_limit = sizeof(lattice::real) == sizeof(double) ? 1e-8 : 1e-4;

}  // namespace

double memory_per_node() {
  // Fields now + next (5 each) and the 14 derived fields in the fields' precision, and the last
  // good state that the run keeps for a failure (5, as a checkpoint in memory, in double).
  // Writing a checkpoint briefly needs 5 more for its file image.
  return double((2 * 5 + 14) * sizeof(lattice::real) + 5 * sizeof(double));
}

Derived derive(const io::Case& given, const fluid::Box& box) {
  const io::Case c = io::scaled(given);
  Derived d{};
  d.coexistence = fluid::maxwell_construction(phase_params(c));
  d.pressure_gradient = c.fluid.pressure_drop / c.lattice.nx + c.fluid.body_force[0];
  d.nodes = double(box.nodes());
  d.fluid_nodes = double(box.live_nodes());
  if (c.pipe) {
    const geometry::Pipe pipe = io::make_pipe(c);
    d.u_max = fluid::pipe_centreline(pipe, d.pressure_gradient, c.fluid.viscosity_outer);
    d.width = c.pipe->diameter;
    d.wall = wall_points(c);
  } else {
    d.u_max = fluid::channel_centreline(box, d.pressure_gradient, c.fluid.viscosity_outer);
    d.width = fluid::channel_width(box);
  }
  d.length = c.cells.empty() ? d.width : c.cells[0].diameter;
  // Per value of a field (its rows' padding included); the IBM stencil: 64 (node, weight) pairs
  // per point, stored both ways.
  d.memory_bytes = double(box.size()) * memory_per_node() + double(d.wall.x.size()) * 64 * 2 * 16;
  return d;
}

fluid::Box make_box(const io::Case& c, fluid::Exchange* ex) {
  const fluid::Face fy = face(c.boundary.y), fz = face(c.boundary.z);
  fluid::Box box = ex && ex->ranks() > 1
                       ? fluid::Box(lattice::split_x(c.lattice.nx, ex->ranks(), ex->rank()),
                                    c.lattice.ny, c.lattice.nz, fy, fz)
                       : fluid::Box(c.lattice.nx, c.lattice.ny, c.lattice.nz, fy, fz);
  if (c.pipe) box.set_dead(fluid::dead_nodes(box, io::make_pipe(c)));
  return box;
}

fluid::Fluid make_fluid(const io::Case& c, fluid::Exchange* ex) {
  const fluid::Box box = make_box(c, ex);
  fluid::FluidParams p;
  p.mu_outer = c.fluid.viscosity_outer;
  p.mu_inner = c.fluid.viscosity_inner;
  p.pressure_drop = c.fluid.pressure_drop;
  p.body_force = c.fluid.body_force;
  p.phase = phase_params(c);
  p.coexistence = fluid::maxwell_construction(p.phase);
  p.exact_pressure_moment = c.pipe && c.pipe->flux_correction;
  if (p.exact_pressure_moment)  // its sound's damping made up below 1/12 (fluid/stability.hpp)
    p.bulk_viscosity = fluid::flux_correction_bulk_viscosity(io::filling_viscosity(c));
  fluid::Fluid fl(box, p);
  if (box.slab.split()) fl.exchange = ex;
  initialise_phase(c, fl);
  return fl;
}

Simulation make_simulation(const io::Case& given, fluid::Exchange* ex) {
  const io::Case c = io::scaled(given);
  Simulation s{make_fluid(c, ex), std::nullopt, {}, 0};
  if (c.pipe) {
    s.walls = fluid::make_wall_forcing(s.fluid.box, wall_points(c), c.pipe->forcing_iterations,
                                       c.pipe->flux_correction);
    s.walls->exchange = s.fluid.exchange;
  }
  s.membranes.exchange = s.fluid.exchange;
  s.membranes.viscosity = c.fluid.viscosity_membrane;
  s.membranes.conserve_volume = c.coupling.volume_correction;
  // The share of V + F in the vertex velocity (coupling::interpolate_velocity).
  switch (c.coupling.vertex_velocity) {
    case io::VertexVelocity::time_centred:
      s.membranes.velocity_alpha = 0.5;
      break;
    case io::VertexVelocity::streamed:
      s.membranes.velocity_alpha = 1.0;
      break;
    case io::VertexVelocity::eq25:
      s.membranes.velocity_alpha = 0.0;
      break;
  }
  for (const io::CellSection& k : c.cells) {
    membrane::Moduli m;
    m.stretch = k.stretch_modulus;
    m.local_area = k.local_area_modulus;
    m.global_area = k.global_area_modulus;
    m.volume = k.volume_modulus;
    m.bending = k.bending_modulus;
    s.membranes.cells.push_back(coupling::make_cell(membrane::octahedron_sphere(k.subdivisions),
                                                    io::initial_vertices(k), m));
  }
  if (!c.cells.empty()) coupling::initialise_phase(s.membranes, s.fluid);
  return s;
}

void time_step(Simulation& s, StepTimes* times) {
  using clock = std::chrono::steady_clock;
  auto t = clock::now();
  auto lap = [&](double StepTimes::*phase) {  // adds the time since the last lap to a phase
    if (!times) return;
    const auto now = clock::now();
    times->*phase += std::chrono::duration<double>(now - t).count();
    t = now;
  };
  const bool cells = !s.membranes.cells.empty();
  if (cells) coupling::spread_membrane_forces(s.membranes, s.fluid);  // 1. F_j(t) -> grid
  lap(&StepTimes::cells);
  s.fluid.steps = std::uint64_t(s.step);  // phi's rounding's seed: a restart's the same
  fluid::step(s.fluid);  // 3. Eqs. 5-16 with F
  lap(&StepTimes::fluid);
  if (cells) {  // 2. U_j from u(t) (now in `next`) and V + F
    coupling::interpolate_velocity(s.membranes, s.fluid.next, s.fluid.d,
                                   s.fluid.params.body_force, s.membranes.velocity_alpha);
  }
  if (cells && s.membranes.conserve_volume)  //    beyond the paper: V stays V_0
    s.volume_correction = coupling::conserve_volume(s.membranes);
  lap(&StepTimes::cells);
  if (s.walls) fluid::apply_wall_forcing(*s.walls, s.fluid.now);  //    Eqs. 17-24: u(t+1)
  lap(&StepTimes::walls);
  if (cells) coupling::move_vertices(s.membranes);  // 4. Eq. 25
  lap(&StepTimes::cells);
  ++s.step;
}

void initialise_phase(const io::Case& c, fluid::Fluid& fl) {
  const fluid::Box& b = fl.box;
  const fluid::Coexistence co = fl.params.coexistence;
  for (int z = 0; z < b.nz; ++z)
    for (int y = 0; y < b.ny; ++y)
      for (int x = 0; x < b.nx; ++x) {
        double phi = co.phi_min;
        switch (c.phase_field.initial) {
          case io::InitialPhase::outer:
            phi = co.phi_min;
            break;
          case io::InitialPhase::inner:
            phi = co.phi_max;
            break;
          case io::InitialPhase::two_layer_y:  // inner fluid below the middle plane
            phi = fluid::interface_profile(co, y - 0.5 * (b.ny - 1));
            break;
          case io::InitialPhase::two_layer_z:
            phi = fluid::interface_profile(co, z - 0.5 * (b.nz - 1));
            break;
        }
        fl.now.phi[b.index(x, y, z)] = phi;
      }
}

namespace {

constexpr const char* field_names[5] = {"phi", "p", "ux", "uy", "uz"};

template <class Fields>  // fluid::Fields or const fluid::Fields
auto* field(Fields& f, int k) {
  decltype(&f.phi) all[5] = {&f.phi, &f.p, &f.ux, &f.uy, &f.uz};
  return all[k];
}

std::vector<double> flatten(const std::vector<membrane::Vec3>& v) {
  std::vector<double> out;
  out.reserve(3 * v.size());
  for (const membrane::Vec3& p : v) {
    out.push_back(p.x);
    out.push_back(p.y);
    out.push_back(p.z);
  }
  return out;
}

void unflatten(const io::Checkpoint& cp, const std::string& name, std::vector<membrane::Vec3>& v) {
  const std::vector<double>& a = cp.array(name);
  if (a.size() != 3 * v.size()) {
    throw io::CheckpointError("checkpoint '" + cp.source.string() + "': '" + name + "' has " +
                              std::to_string(a.size() / 3) + " vertices, the case's cell " +
                              std::to_string(v.size()));
  }
  for (std::size_t j = 0; j < v.size(); ++j)
    v[j] = {a[3 * j], a[3 * j + 1], a[3 * j + 2]};
}

}  // namespace

void save_state(const Simulation& s, io::Checkpoint& cp) {
  save_state(s, s.fluid.box, s.fluid.now, cp);
}

void save_state(const Simulation& s, const fluid::Box& whole, const fluid::Fields& now,
                io::Checkpoint& cp) {
  cp.integers["step"] = s.step;
  cp.integers["nx"] = whole.nx;
  cp.integers["ny"] = whole.ny;
  cp.integers["nz"] = whole.nz;
  cp.integers["cells"] = std::int64_t(s.membranes.cells.size());
  for (int k = 0; k < 5; ++k)
    cp.arrays[field_names[k]] = fluid::nodes_of(whole, *field(now, k));
  for (std::size_t k = 0; k < s.membranes.cells.size(); ++k) {
    const coupling::Cell& c = s.membranes.cells[k];
    cp.arrays["cell" + std::to_string(k) + ".x"] = flatten(c.x);
    cp.arrays["cell" + std::to_string(k) + ".velocity"] = flatten(c.velocity);
  }
}

void restore_state(const io::Checkpoint& cp, Simulation& s) {
  const fluid::Box& b = s.fluid.box;
  const std::string where = "checkpoint '" + cp.source.string() + "': ";
  if (cp.integer("nx") != b.nx_global() || cp.integer("ny") != b.ny || cp.integer("nz") != b.nz) {
    throw io::CheckpointError(where + "its box " + std::to_string(cp.integer("nx")) + " x " +
                              std::to_string(cp.integer("ny")) + " x " +
                              std::to_string(cp.integer("nz")) + " is not the case's");
  }
  if (cp.integer("cells") != std::int64_t(s.membranes.cells.size())) {
    throw io::CheckpointError(where + "it holds " + std::to_string(cp.integer("cells")) +
                              " cells, the case " + std::to_string(s.membranes.cells.size()));
  }
  const std::size_t whole = std::size_t(b.nx_global()) * b.ny * b.nz;
  for (int k = 0; k < 5; ++k) {
    const std::vector<double>& a = cp.array(field_names[k]);
    if (a.size() != whole) throw io::CheckpointError(where + "field sizes do not match");
    fluid::Field& f = *field(s.fluid.now, k);
    if (!b.slab.split()) {
      fluid::set_nodes(b, a, f);
      continue;
    }
    for (int z = 0; z < b.nz; ++z)  // this slab's planes, ghosts included
      for (int y = 0; y < b.ny; ++y)
        for (int x = 0; x < b.nx; ++x)
          f[b.index(x, y, z)] =
              a[std::size_t(b.slab.global(x)) + std::size_t(b.nx_global()) * (y + std::size_t(b.ny) * z)];
  }
  for (std::size_t k = 0; k < s.membranes.cells.size(); ++k) {
    coupling::Cell& c = s.membranes.cells[k];
    unflatten(cp, "cell" + std::to_string(k) + ".x", c.x);
    unflatten(cp, "cell" + std::to_string(k) + ".velocity", c.velocity);
  }
  s.step = cp.integer("step");
}

bool same_physics(const io::Case& a, const io::Case& b) {
  io::Case x = a, y = b;
  x.run = y.run = io::RunSection{};
  x.output = y.output = io::OutputSection{};
  return x == y;
}

namespace {

// The axis of the pipe, or the centre of the box's cross-section.
std::array<double, 2> axis_of(const io::Case& c) {
  if (c.pipe) return c.pipe->center;
  return {0.5 * (c.lattice.ny - 1), 0.5 * (c.lattice.nz - 1)};
}

// What the flow at x = nx/2 says about the wall: the fitted hydraulic radius (circular pipe:
// the zero of the parabola fitted to the inner 70 % of the profile through the axis; square
// pipe: the side for which the series solution gives the measured centreline velocity).
struct WallDiagnostics {
  double curvature = NAN, hydraulic_radius = NAN, wall_slip = NAN;
};

// box, now: the whole box; slip: fluid::wall_slip of the state.
WallDiagnostics diagnose_wall(const io::Case& c, const fluid::Box& box, const fluid::Fields& now,
                              double slip, double G, double u_centre) {
  WallDiagnostics w;
  if (!c.pipe) return w;
  const auto [cy, cz] = axis_of(c);
  const std::vector<double> u = fluid::line_through(box, now.ux, box.nx / 2, cy, cz, 'y');
  std::vector<double> coord(u.size());
  for (std::size_t j = 0; j < u.size(); ++j)
    coord[j] = double(j);
  const double half = 0.5 * geometry::size_at(io::make_pipe(c), box.nx / 2);
  const fluid::ParabolaFit fit = fluid::fit_parabola(coord, u, cy, 0.7 * half);
  w.curvature = fit.curvature;
  if (c.pipe->shape == geometry::PipeShape::circular) {
    w.hydraulic_radius = fit.radius;
  } else {
    const double per_unit = fluid::duct_centreline(G, c.fluid.viscosity_outer, 1.0, 1.0);
    w.hydraulic_radius = 0.5 * std::sqrt(u_centre / per_unit);  // half the fitted side
  }
  w.wall_slip = slip / std::abs(u_centre);
  return w;
}

}  // namespace

namespace {

constexpr double volume_drift_limit = 0.05;  // a cell losing 5 % of its volume has failed

// SIGINT / SIGTERM: the run stops after the current step, with a checkpoint.
std::atomic<int> stop_signal{0};  // lock-free: the handler may run on any thread
extern "C" void on_stop_signal(int sig) {
  stop_signal = sig;
}

// Installs the handlers for the lifetime of a run and restores the previous ones.
class StopSignals {
 public:
  StopSignals() {
    stop_signal = 0;
    old_int_ = std::signal(SIGINT, on_stop_signal);
    old_term_ = std::signal(SIGTERM, on_stop_signal);
  }
  ~StopSignals() {
    std::signal(SIGINT, old_int_);
    std::signal(SIGTERM, old_term_);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  void (*old_int_)(int);
  void (*old_term_)(int);
};

// What a run accumulates beyond the state (saved in checkpoints as well): the initial sum of
// phi, the largest Gamma and axial velocity of each cell, the snapshots written so far, the
// largest volume correction of the output steps.
struct Record {
  double phi_initial = 0;
  double max_volume_correction = 0;
  std::vector<double> max_gamma, max_ux;
  std::vector<double> snapshots;  // steps

  // The maxima with one more row of timeseries.csv.
  void add_row(const std::vector<coupling::CellState>& cells, double volume_correction) {
    for (std::size_t k = 0; k < cells.size(); ++k) {
      max_gamma[k] = std::max(max_gamma[k], cells[k].gamma);
      max_ux[k] = std::max(max_ux[k], cells[k].velocity.x);
    }
    max_volume_correction = std::max(max_volume_correction, volume_correction);
  }
};

void save_record(const Record& r, io::Checkpoint& cp) {
  cp.arrays["record.phi_initial"] = {r.phi_initial};
  cp.arrays["record.max_volume_correction"] = {r.max_volume_correction};
  cp.arrays["record.max_gamma"] = r.max_gamma;
  cp.arrays["record.max_ux"] = r.max_ux;
  cp.arrays["record.snapshots"] = r.snapshots;
}

Record restore_record(const io::Checkpoint& cp, std::size_t cells) {
  Record r;
  r.max_gamma = cp.array("record.max_gamma");
  r.max_ux = cp.array("record.max_ux");
  r.snapshots = cp.array("record.snapshots");
  const std::vector<double>& phi = cp.array("record.phi_initial");
  if (phi.size() != 1 || r.max_gamma.size() != cells || r.max_ux.size() != cells) {
    throw io::CheckpointError("checkpoint '" + cp.source.string() +
                              "': its record does not fit the case's " + std::to_string(cells) +
                              " cells");
  }
  r.phi_initial = phi[0];
  const auto correction = cp.arrays.find("record.max_volume_correction");  // absent in older checkpoints
  if (correction != cp.arrays.end() && correction->second.size() == 1)
    r.max_volume_correction = correction->second[0];
  return r;
}

// With [units] the same quantities in physical units follow: time_ms, then per cell its centroid
// in um and its velocity in mm/s.
std::vector<std::string> series_columns(std::size_t cells, bool units) {
  std::vector<std::string> cols = {"step", "t_star", "flow_rate"};
  for (std::size_t k = 0; k < cells; ++k) {
    for (const char* q :
         {"x", "y", "z", "ux", "uy", "uz", "dx", "dy", "dz", "gamma", "area", "volume"})
      cols.push_back("cell" + std::to_string(k) + "_" + q);
  }
  if (!units) return cols;
  cols.push_back("time_ms");
  for (std::size_t k = 0; k < cells; ++k) {
    for (const char* q : {"x_um", "y_um", "z_um", "ux_mm_s", "uy_mm_s", "uz_mm_s"})
      cols.push_back("cell" + std::to_string(k) + "_" + q);
  }
  return cols;
}

std::string numbered(const char* prefix, long step, const char* ext) {
  char name[64];
  std::snprintf(name, sizeof name, "%s_%08ld.%s", prefix, step, ext);
  return name;
}

// All cells in one surface: vertex velocity and force as point data.
std::string cells_vtp(const coupling::Membranes& m) {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<int, 3>> triangles;
  io::PointVectors velocity{"velocity", {}}, force{"force", {}};
  for (const coupling::Cell& c : m.cells) {
    const int base = int(points.size());
    for (std::size_t j = 0; j < c.x.size(); ++j) {
      points.push_back({c.x[j].x, c.x[j].y, c.x[j].z});
      velocity.values.push_back({c.velocity[j].x, c.velocity[j].y, c.velocity[j].z});
      force.values.push_back({c.force[j].x, c.force[j].y, c.force[j].z});
    }
    for (const membrane::Triangle& t : c.mesh.triangles)
      triangles.push_back({base + t[0], base + t[1], base + t[2]});
  }
  return io::poly_data_vtp(points, triangles, {velocity, force});
}

// The time loop with its outputs, checks and checkpoints.
class Runner {
 public:
  Runner(const io::Case& c, const RunOptions& opt, std::ostream& log, std::ostream& err)
      : c_(c),
        opt_(opt),
        log_(log),
        err_(err),
        sim_(make_simulation(c, opt.exchange)),
        ex_(sim_.fluid.exchange),
        root_(!ex_ || ex_->rank() == 0),
        scaled_(io::scaled(c)),
        whole_box_(ex_ ? make_box(scaled_) : fluid::Box{}),
        der_(derive(c, whole_box())),
        units_(physical_scale(c)) {
    if (ex_ && root_) whole_now_ = fluid::Fields(whole_box_.size());
  }

  int run();

 private:
  double t_star(long step) const { return double(step) * der_.u_max / der_.length; }
  std::vector<coupling::CellState> cell_states() const;
  std::vector<double> series_row(const std::vector<coupling::CellState>& cells) const;
  // Empty when the state is good.
  std::string health(const std::vector<coupling::CellState>& cells) const;
  void snapshot();
  io::Checkpoint checkpoint() const;
  void write_checkpoint(const io::Checkpoint& cp) const {
    if (root_) io::write_checkpoint(opt_.out_dir / checkpoint_name, cp);
  }
  // The whole box and, on rank 0, its fields now: what every output reads. gather_whole()
  // collects them from the slabs (every rank calls it); without ranks they are the simulation's.
  const fluid::Box& whole_box() const { return ex_ ? whole_box_ : sim_.fluid.box; }
  const fluid::Fields& whole_now() const { return ex_ ? whole_now_ : sim_.fluid.now; }
  void gather_whole();
  // Rank 0's string on every rank (a decision all ranks must take together). Only rank 0 makes
  // the strings it is given (its writes, its health check of the gathered box); what every rank
  // computes alike (cells_in_box, the kernels' refusals) each rank decides for itself.
  std::string agree(const std::string& s) const { return ex_ ? ex_->broadcast(s) : s; }
  void log_start() const;
  void write_summary(const std::string& status, const std::string& failure, double wall);

  const io::Case& c_;
  const RunOptions& opt_;
  std::ostream& log_;
  std::ostream& err_;
  Simulation sim_;
  fluid::Exchange* ex_;  // null unless the box is split over ranks
  bool root_;            // rank 0 (or the only process): writes the files
  io::Case scaled_;
  fluid::Box whole_box_;  // with ranks: the whole box (every rank) ...
  fluid::Fields whole_now_;  // ... and its fields (rank 0)
  Derived der_;
  std::optional<PhysicalScale> units_;
  // rec_ holds the maxima of the rows on the output grid (saved in checkpoints: a restart
  // continues them); a run that ends off the grid writes one more row, which its own summary
  // counts (summary_record) but a restarted run, which drops that row, does not.
  Record rec_;
  std::optional<std::pair<std::vector<coupling::CellState>, double>> off_grid_row_;
  Record summary_record() const {
    Record r = rec_;
    if (off_grid_row_) r.add_row(off_grid_row_->first, off_grid_row_->second);
    return r;
  }
};

void Runner::gather_whole() {
  if (!ex_) return;
  fluid::Fields& f = sim_.fluid.now;
  const fluid::Field* local[5] = {&f.phi, &f.p, &f.ux, &f.uy, &f.uz};
  fluid::Field* whole[5] = {&whole_now_.phi, &whole_now_.p, &whole_now_.ux, &whole_now_.uy,
                            &whole_now_.uz};
  ex_->gather(sim_.fluid.box, local, whole);
}

std::vector<coupling::CellState> Runner::cell_states() const {
  std::vector<coupling::CellState> out;
  for (const coupling::Cell& cell : sim_.membranes.cells)
    out.push_back(coupling::measure(cell));
  return out;
}

std::vector<double> Runner::series_row(const std::vector<coupling::CellState>& cells) const {
  std::vector<double> row = {double(sim_.step), t_star(sim_.step),
                             fluid::flow_rate(whole_box(), whole_now(), whole_box().nx / 2)};
  for (const coupling::CellState& st : cells) {
    row.insert(row.end(), {st.centroid.x, st.centroid.y, st.centroid.z, st.velocity.x,
                           st.velocity.y, st.velocity.z, st.extent.x, st.extent.y, st.extent.z,
                           st.gamma, st.area, st.volume});
  }
  if (!units_) return row;
  row.push_back(double(sim_.step) * units_->dt_ms);
  for (const coupling::CellState& st : cells) {
    const double l = units_->dx_um, v = units_->velocity_mm_s;
    row.insert(row.end(), {st.centroid.x * l, st.centroid.y * l, st.centroid.z * l,
                           st.velocity.x * v, st.velocity.y * v, st.velocity.z * v});
  }
  return row;
}

// Every vertex finite and inside the box (away from its wall faces): checked after every step,
// since the next step's stencil needs it.
std::string cells_in_box(const Simulation& sim) {
  const fluid::Box& b = sim.fluid.box;
  for (std::size_t k = 0; k < sim.membranes.cells.size(); ++k)
    for (const membrane::Vec3& v : sim.membranes.cells[k].x) {
      if (!(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z))) {
        return "non-finite vertex of cell " + std::to_string(k) + " at step " +
               std::to_string(sim.step) + " (the flow blew up)";
      }
      const bool inside = (b.y.face == fluid::Face::periodic || (v.y >= 0 && v.y <= b.ny - 1)) &&
                          (b.z.face == fluid::Face::periodic || (v.z >= 0 && v.z <= b.nz - 1));
      if (!inside) {
        return "cell " + std::to_string(k) + " left the fluid at step " + std::to_string(sim.step) +
               ": a vertex at (" + io::format_number(v.x) + ", " + io::format_number(v.y) + ", " +
               io::format_number(v.z) + ")";
      }
    }
  return "";
}

std::string Runner::health(const std::vector<coupling::CellState>& cells) const {
  const fluid::Box& box = whole_box();
  const fluid::Fields& now = whole_now();
  const std::string at = " at step " + std::to_string(sim_.step);
  const double umax = fluid::max_speed(box, now);
  if (!(umax <= speed_limit)) {
    return (std::isfinite(umax) ? "velocity above the lattice limit 0.1"
                                : "non-finite value in the fluid fields") +
           at + ", first at " + describe_bad_node(box, now, speed_limit);
  }
  const double drift = std::abs(fluid::total_phi(box, now) - rec_.phi_initial) / rec_.phi_initial;
  if (!(drift <= phi_drift_limit)) {
    return "sum of phi drifted by " + io::format_number(drift) + " (relative)" + at +
           ", conservation is broken";
  }
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const coupling::CellState& st = cells[k];
    const double dv = std::abs(st.volume - 1.0);
    if (!(dv <= volume_drift_limit)) {
      return "cell " + std::to_string(k) + " volume changed by " +
             io::format_number(std::round(dv * 1e4) / 100) + " % (limit 5 %)" + at +
             ", centroid (" + io::format_number(st.centroid.x) + ", " +
             io::format_number(st.centroid.y) + ", " + io::format_number(st.centroid.z) + ")";
    }
  }
  return "";
}

void Runner::snapshot() {
  const long step = sim_.step;
  // The forces and membrane flags of the vertices as they are now (the step recomputes both).
  if (!sim_.membranes.cells.empty()) coupling::spread_membrane_forces(sim_.membranes, sim_.fluid);
  rec_.snapshots.push_back(double(step));
  if (!root_) return;
  // One image of the whole box (gathered from the slabs): ParaView opens it as one data set.
  std::vector<std::size_t> flagged;
  coupling::flagged_nodes(sim_.membranes, whole_box(), flagged);
  const std::string fluid_file = numbered("fluid", step, "vti");
  io::write_file_atomic(opt_.out_dir / fluid_file,
                        io::image_data_vti(whole_box(), whole_now(), flagged));
  if (!sim_.membranes.cells.empty()) {
    io::write_file_atomic(opt_.out_dir / numbered("cell", step, "vtp"), cells_vtp(sim_.membranes));
  }
  // The snapshots in this folder (a run restarted into another folder has its earlier ones in
  // the first folder).
  std::vector<io::SeriesEntry> entries;
  const auto add = [&](double s, const std::string& file, int part) {
    if (std::filesystem::exists(opt_.out_dir / file)) entries.push_back({s, file, part});
  };
  for (double s : rec_.snapshots) {
    add(s, numbered("fluid", long(s), "vti"), 0);
    if (!sim_.membranes.cells.empty()) add(s, numbered("cell", long(s), "vtp"), 1);
  }
  io::write_file_atomic(opt_.out_dir / "series.pvd", io::collection_pvd(entries));
}

io::Checkpoint Runner::checkpoint() const {
  io::Checkpoint cp;
  cp.integers["step"] = sim_.step;
  if (!root_) return cp;  // rank 0 holds and writes the checkpoint of the whole box
  save_state(sim_, whole_box(), whole_now(), cp);
  save_record(rec_, cp);
  cp.texts["case"] = io::to_toml(c_);
  cp.texts["version"] = version;
  return cp;
}

void Runner::log_start() const {
  const fluid::Box& box = whole_box();
  log_ << "rbcflow " << version << ": " << opt_.case_label << "\n"
       << "  box " << box.nx << " x " << box.ny << " x " << box.nz << " (" << box.nodes()
       << " nodes, " << box.live_nodes() << " carry flow), " << c_.run.steps << " steps, "
       << omp_get_max_threads() << " threads";
  if (ex_) log_ << " on each of " << ex_->ranks() << " MPI ranks (slabs along x)";
  if (sizeof(lattice::real) != sizeof(double)) log_ << ", fields in single precision";
  log_ << "\n";
  if (c_.pipe) {
    log_ << "  pipe: " << io::to_string(c_.pipe->shape) << ", " << der_.wall.x.size()
         << " wall points on " << der_.wall.rings << " rings\n";
  }
  for (std::size_t k = 0; k < c_.cells.size(); ++k) {
    const io::CellSection& cell = c_.cells[k];
    log_ << "  cell " << k << ": " << membrane::to_string(cell.shape) << ", D0 "
         << io::format_number(cell.diameter) << ", " << sim_.membranes.cells[k].x.size()
         << " vertices, centre (" << io::format_number(cell.center[0]) << ", "
         << io::format_number(cell.center[1]) << ", " << io::format_number(cell.center[2]) << ")\n";
  }
  if (c_.similarity.factor != 1.0) log_ << "  " << similarity_line(c_) << "\n";
  if (c_.coupling.volume_correction && !c_.cells.empty())
    log_ << "  volume correction on: each move returns the cells to their reference volume\n";
  if (opt_.restart) log_ << "  continuing from step " << sim_.step << "\n";
  log_ << "  output: " << opt_.out_dir.string() << "\n";
}

void Runner::write_summary(const std::string& status, const std::string& failure, double wall) {
  const Record rec = summary_record();
  gather_whole();  // every rank takes part in these two
  const double slip = sim_.walls ? fluid::wall_slip(*sim_.walls, sim_.fluid.now) : NAN;
  if (!root_) return;
  const fluid::Box& box = whole_box();
  const fluid::Fields& now = whole_now();
  const int xm = box.nx / 2;
  const auto [cy, cz] = axis_of(c_);
  const double u_centre = fluid::axis_velocity(box, now, xm, cy, cz);
  const long done = sim_.step - (opt_.restart ? opt_.restart->integer("step") : 0);
  nlohmann::json s;
  s["version"] = version;
  s["status"] = status;
  if (!failure.empty()) s["failure"] = failure;
  s["steps_requested"] = c_.run.steps;
  s["steps_done"] = sim_.step;
  if (opt_.restart) s["restarted_from_step"] = opt_.restart->integer("step");
  s["wall_time_s"] = wall;
  s["mlups"] = wall > 0 ? double(box.nodes()) * double(done) / wall / 1e6 : 0.0;
  s["threads"] = omp_get_max_threads();
  s["ranks"] = ex_ ? ex_->ranks() : 1;
  s["precision"] = sizeof(lattice::real) == sizeof(double) ? "double" : "single";
  s["nodes"] = box.nodes();
  s["fluid_nodes"] = box.live_nodes();
  s["phi_min"] = der_.coexistence.phi_min;
  s["phi_max"] = der_.coexistence.phi_max;
  s["similarity_factor"] = c_.similarity.factor;
  if (c_.coupling.volume_correction && !sim_.membranes.cells.empty()) {
    // The largest change of a vertex velocity that kept the volumes (output steps), against
    // U_max: a size the reader can judge the correction by.
    s["volume_correction_max"] = rec.max_volume_correction;
    s["volume_correction_max_over_u_max"] = number_or_null(rec.max_volume_correction / der_.u_max);
  }
  s["pressure_drop_run"] = scaled_.fluid.pressure_drop;
  s["pressure_gradient"] = der_.pressure_gradient;
  s["u_max_poiseuille"] = number_or_null(der_.u_max);
  s["channel_width"] = der_.width;
  s["t_star_length"] = der_.length;
  s["t_star"] = number_or_null(t_star(sim_.step));
  s["u_centerline"] = number_or_null(u_centre);
  s["flow_rate"] = number_or_null(fluid::flow_rate(box, now, xm));
  if (c_.pipe) {
    const WallDiagnostics w =
        diagnose_wall(scaled_, box, now, slip, der_.pressure_gradient, u_centre);
    s["wall_points"] = der_.wall.x.size();
    s["wall_point_spacing"] = der_.wall.contour_spacing;
    s["wall_ring_spacing"] = der_.wall.ring_spacing;
    s["profile_curvature"] = number_or_null(w.curvature);
    s["profile_curvature_poiseuille"] = -der_.pressure_gradient / (4 * c_.fluid.viscosity_outer);
    s["hydraulic_radius"] = number_or_null(w.hydraulic_radius);
    s["wall_slip"] = number_or_null(w.wall_slip);
  }
  nlohmann::json cells = nlohmann::json::array();
  for (std::size_t k = 0; k < sim_.membranes.cells.size(); ++k) {
    const coupling::CellState st = coupling::measure(sim_.membranes.cells[k]);
    const io::CellSection& cs = scaled_.cells[k];
    cells.push_back({
        {"final_gamma", number_or_null(st.gamma)},
        {"max_gamma", number_or_null(rec.max_gamma[k])},
        {"final_ux", number_or_null(st.velocity.x)},
        {"max_ux", number_or_null(rec.max_ux[k])},
        {"final_ux_over_u_max", number_or_null(st.velocity.x / der_.u_max)},
        {"re", number_or_null(st.velocity.x * cs.diameter / c_.fluid.viscosity_inner)},
        {"capillary_number", number_or_null(capillary_number(scaled_, k, der_.u_max))},
        {"centroid", {st.centroid.x, st.centroid.y, st.centroid.z}},
        {"volume_drift", number_or_null(st.volume - 1.0)},
        {"area_drift", number_or_null(st.area - 1.0)},
    });
  }
  s["cells"] = cells;
  if (units_) {
    nlohmann::json u;
    u["cell_diameter_um"] = c_.units->cell_diameter_um;
    u["plasma_viscosity_pa_s"] = c_.units->plasma_viscosity_pa_s;
    u["density_kg_m3"] = c_.units->density_kg_m3;
    u["dx_um"] = units_->dx_um;
    u["dt_ms"] = units_->dt_ms;
    u["velocity_mm_s_per_lattice_unit"] = units_->velocity_mm_s;
    u["time_ms"] = double(sim_.step) * units_->dt_ms;
    u["u_max_mm_s"] = number_or_null(der_.u_max * units_->velocity_mm_s);
    for (std::size_t k = 0; k < sim_.membranes.cells.size(); ++k) {
      const coupling::CellState st = coupling::measure(sim_.membranes.cells[k]);
      s["cells"][k]["final_ux_mm_s"] = number_or_null(st.velocity.x * units_->velocity_mm_s);
      s["cells"][k]["max_ux_mm_s"] = number_or_null(rec.max_ux[k] * units_->velocity_mm_s);
      s["cells"][k]["centroid_um"] = {st.centroid.x * units_->dx_um, st.centroid.y * units_->dx_um,
                                      st.centroid.z * units_->dx_um};
    }
    s["units"] = u;
  }
  const double phi_final = fluid::total_phi(box, now);
  s["phi_total_initial"] = rec_.phi_initial;
  s["phi_total_final"] = number_or_null(phi_final);
  s["phi_drift_relative"] =
      number_or_null(std::abs(phi_final - rec_.phi_initial) / rec_.phi_initial);
  io::write_file_atomic(opt_.out_dir / "summary.json", s.dump(2) + "\n");
}

int Runner::run() {
  const fluid::Box& box = whole_box();
  const std::size_t ncells = sim_.membranes.cells.size();
  StopSignals signals;
  const std::vector<std::string> columns = series_columns(ncells, units_.has_value());
  std::optional<io::CsvAppender> series;  // rank 0 writes every file
  const std::filesystem::path series_file = opt_.out_dir / "timeseries.csv";
  if (opt_.restart) {  // everything that can refuse the checkpoint comes before any write
    restore_state(*opt_.restart, sim_);
    rec_ = restore_record(*opt_.restart, ncells);
  } else {
    rec_.max_gamma.assign(ncells, -std::numeric_limits<double>::infinity());
    rec_.max_ux = rec_.max_gamma;
  }
  gather_whole();
  // Rank 0's writes can fail alone (a folder it cannot make, a full disk): the ranks agree on
  // it before the first step, so that the others do not wait for it in the steps' exchanges.
  std::string setup_error;
  io::Checkpoint last_good;
  try {
    if (root_) {
      io::ensure_directory(opt_.out_dir);
      if (opt_.restart) {
        // Into another folder: the rows up to the checkpoint from the series beside it, so
        // that this folder's series is the whole run's.
        const std::filesystem::path beside = opt_.restart_file.parent_path() / "timeseries.csv";
        if (!std::filesystem::exists(series_file) && std::filesystem::exists(beside))
          io::write_file_atomic(series_file, io::read_file(beside));
        // Rows up to the checkpoint on the output grid: a last row off the grid (a run that
        // ended there) is not one the uninterrupted run would have.
        const long kept = sim_.step - sim_.step % c_.run.output_every;
        series.emplace(io::CsvAppender::resume(series_file, columns, double(kept)));
      } else {
        rec_.phi_initial = fluid::total_phi(box, whole_now());
        series.emplace(series_file, columns);
      }
      io::write_file_atomic(opt_.out_dir / "case.toml", io::to_toml(c_));
    }
    if (!opt_.quiet && root_) log_start();
    if (!opt_.restart) {
      if (root_) series->row(series_row(cell_states()));
      if (c_.run.snapshot_every > 0) snapshot();
    }
    last_good = checkpoint();  // rank 0's copy of the whole box (its memory alone)
  } catch (const std::exception& e) {
    setup_error = e.what();
  }
  if (const std::string e = agree(setup_error); !e.empty()) {
    err_ << "rbcflow: " << e << "\n";
    return 1;
  }

  Progress progress(opt_.progress && !opt_.quiet && root_, sim_.step, c_.run.steps,
                    double(box.nodes()));
  std::string failure, status = "completed";
  const auto start = std::chrono::steady_clock::now();
  const long first = sim_.step;
  const auto every = [&](long n) { return n > 0 && sim_.step % n == 0; };
  try {
    while (sim_.step < c_.run.steps) {
      time_step(sim_);
      failure = cells_in_box(sim_);  // the same on every rank: each holds all cells
      if (!failure.empty()) break;
      const bool output_step = every(c_.run.output_every) || sim_.step == c_.run.steps;
      const bool snapshot_step = every(c_.run.snapshot_every);
      const bool checkpoint_step = every(c_.run.checkpoint_every);
      // A signal reaches the ranks at different steps: they stop when any has one.
      const bool stop = ex_ ? ex_->max(stop_signal != 0 ? 1.0 : 0.0) > 0 : stop_signal != 0;
      if (output_step || snapshot_step || checkpoint_step || stop) {
        gather_whole();
        const std::vector<coupling::CellState> cells = cell_states();
        failure = agree(root_ ? health(cells) : "");  // never write a bad state
        if (!failure.empty()) break;
        if (output_step) {  // the maxima of the rows, so that a restart samples the same steps
          if (every(c_.run.output_every))
            rec_.add_row(cells, sim_.volume_correction);
          else  // the last step, off the grid
            off_grid_row_.emplace(cells, sim_.volume_correction);
        }
        std::string io_error;  // rank 0's writes fail alone; all ranks stop together
        try {
          if (output_step && root_) series->row(series_row(cells));
          if (snapshot_step) snapshot();
          last_good = checkpoint();
          if (checkpoint_step) write_checkpoint(last_good);
        } catch (const std::exception& e) {
          io_error = std::string(e.what()) + " (at step " + std::to_string(sim_.step) + ")";
        }
        failure = agree(io_error);
        if (!failure.empty()) break;
      }
      if (stop) {
        status = "interrupted";
        break;
      }
      progress.update(sim_.step);
    }
  } catch (const std::exception& e) {  // an I/O error, or a cell the kernels cannot hold
    failure = std::string(e.what()) + " (at step " + std::to_string(sim_.step) + ")";
  }
  progress.finish();
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  const std::filesystem::path ckpt = opt_.out_dir / checkpoint_name;
  // The last state that passed the checks, then the summary, which gathers the final state (every
  // rank takes part): the checkpoint's write, rank 0's alone, may fail (the failure may be that
  // it cannot write), and is said after the gather, so that no rank is left waiting in it.
  std::string checkpoint_error;
  try {
    write_checkpoint(last_good);
  } catch (const std::exception& e) {
    checkpoint_error = e.what();
  }
  const bool saved = checkpoint_error.empty();
  if (failure.empty() && !saved)
    failure = checkpoint_error + " (at step " + std::to_string(sim_.step) + ")";
  write_summary(failure.empty() ? status : "failed", failure, wall);
  if (!failure.empty()) {
    err_ << "rbcflow: run failed: " << failure << "; the last good state (step "
         << last_good.integer("step") << ") "
         << (saved ? "is in " + ckpt.string() : "could not be written: " + checkpoint_error)
         << "\n";
    return 1;
  }
  if (status == "interrupted") {
    err_ << "rbcflow: interrupted by " << (stop_signal == SIGINT ? "SIGINT" : "SIGTERM")
         << " at step " << sim_.step << "; continue with: rbcflow run --restart " << ckpt.string()
         << "\n";
    return 1;
  }
  if (!root_) return 0;
  const fluid::Fields& now = whole_now();
  const auto [cy, cz] = axis_of(c_);
  const int xm = box.nx / 2;
  if (c_.output.profiles) {
    io::write_file_atomic(opt_.out_dir / "profile_y.csv", io::profile_csv(box, now, 'y', xm, cy, cz));
    io::write_file_atomic(opt_.out_dir / "profile_z.csv", io::profile_csv(box, now, 'z', xm, cy, cz));
  }
  if (!opt_.quiet) {
    const double mlups =
        wall > 0 ? double(box.nodes()) * double(sim_.step - first) / wall / 1e6 : 0;
    log_ << "  done: " << sim_.step << " steps in "
         << io::format_number(std::round(wall * 100) / 100) << " s ("
         << io::format_number(std::round(mlups * 100) / 100) << " MLUPS), centreline u = "
         << io::format_number(fluid::axis_velocity(box, now, xm, cy, cz))
         << " (analytic " << io::format_number(der_.u_max) << ")\n";
    const Record rec = summary_record();
    for (std::size_t k = 0; k < ncells; ++k) {
      const coupling::CellState st = coupling::measure(sim_.membranes.cells[k]);
      log_ << "  cell " << k << ": Gamma " << io::format_number(st.gamma) << " (max "
           << io::format_number(rec.max_gamma[k]) << "), u " << io::format_number(st.velocity.x)
           << " = " << io::format_number(st.velocity.x / der_.u_max) << " U_max, volume "
           << io::format_number(st.volume) << ", area " << io::format_number(st.area) << "\n";
    }
  }
  return 0;
}

}  // namespace

std::optional<PhysicalScale> physical_scale(const io::Case& c) {
  if (!c.units || c.cells.empty()) return std::nullopt;
  const io::UnitsSection& u = *c.units;
  const double dx_m = u.cell_diameter_um * 1e-6 / c.cells[0].diameter;
  const double nu = u.plasma_viscosity_pa_s / u.density_kg_m3;  // m^2/s
  const double dt_s = c.similarity.factor * c.fluid.viscosity_outer * dx_m * dx_m / nu;
  return PhysicalScale{dx_m * 1e6, dt_s * 1e3, dx_m / dt_s * 1e3};
}

double capillary_number(const io::Case& scaled_case, std::size_t cell, double u_max) {
  const io::CellSection& k = scaled_case.cells.at(cell);
  return scaled_case.fluid.viscosity_outer * u_max * k.diameter * k.diameter / k.stretch_modulus;
}

std::string similarity_line(const io::Case& c) {
  const io::Case s = io::scaled(c);
  const auto g = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return std::string(buf);
  };
  std::string line = "similarity scaling x" + g(c.similarity.factor) + ": pressure drop " +
                     g(c.fluid.pressure_drop) + " -> " + g(s.fluid.pressure_drop);
  if (!c.cells.empty()) {
    line += ", moduli " + g(c.cells[0].stretch_modulus) + " -> " + g(s.cells[0].stretch_modulus) +
            " (capillary number kept; Re and the speed grow by the factor)";
  }
  return line;
}

int run(const io::Case& c, const RunOptions& opt, std::ostream& log, std::ostream& err) {
  Runner r(c, opt, log, err);
  return r.run();
}

}  // namespace app
