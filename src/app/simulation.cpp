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
std::string describe_bad_node(const fluid::Fluid& fl, double limit) {
  const fluid::Box& b = fl.box;
  for (int z = 0; z < b.nz; ++z)
    for (int y = 0; y < b.ny; ++y)
      for (int x = 0; x < b.nx; ++x) {
        const std::size_t n = b.index(x, y, z);
        const double u = std::sqrt(fl.now.ux[n] * fl.now.ux[n] + fl.now.uy[n] * fl.now.uy[n] +
                                   fl.now.uz[n] * fl.now.uz[n]);
        if (!std::isfinite(u) || !std::isfinite(fl.now.phi[n]) || !std::isfinite(fl.now.p[n]) ||
            u > limit) {
          return "node (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                 std::to_string(z) + "): |u| = " + io::format_number(u) +
                 ", phi = " + io::format_number(fl.now.phi[n]) +
                 ", p = " + io::format_number(fl.now.p[n]);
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
constexpr double phi_drift_limit = 1e-8;  // sum(phi) is conserved to round-off (model.md §2)

}  // namespace

double memory_per_node() {
  // Fields now + next (5 each), the 14 derived fields, and the last good state that the run keeps
  // for a failure (5, as a checkpoint in memory), in double precision. Writing a checkpoint
  // briefly needs 5 more for its file image.
  return (2 * 5 + 14 + 5) * sizeof(double);
}

Derived derive(const io::Case& given, const fluid::Box& box) {
  const io::Case c = io::scaled(given);
  Derived d{};
  d.coexistence = fluid::maxwell_construction(phase_params(c));
  d.pressure_gradient = c.fluid.pressure_drop / c.lattice.nx + c.fluid.body_force[0];
  d.nodes = double(box.size());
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
  // The IBM stencil: 64 (node, weight) pairs per point, stored both ways.
  d.memory_bytes = d.nodes * memory_per_node() + double(d.wall.x.size()) * 64 * 2 * 16;
  return d;
}

fluid::Fluid make_fluid(const io::Case& c) {
  fluid::Box box(c.lattice.nx, c.lattice.ny, c.lattice.nz, face(c.boundary.y), face(c.boundary.z));
  if (c.pipe) box.set_dead(fluid::dead_nodes(box, io::make_pipe(c)));
  fluid::FluidParams p;
  p.mu_outer = c.fluid.viscosity_outer;
  p.mu_inner = c.fluid.viscosity_inner;
  p.pressure_drop = c.fluid.pressure_drop;
  p.body_force = c.fluid.body_force;
  p.phase = phase_params(c);
  p.coexistence = fluid::maxwell_construction(p.phase);
  p.exact_pressure_moment = c.pipe && c.pipe->flux_correction;
  fluid::Fluid fl(box, p);
  initialise_phase(c, fl);
  return fl;
}

Simulation make_simulation(const io::Case& given) {
  const io::Case c = io::scaled(given);
  Simulation s{make_fluid(c), std::nullopt, {}, 0};
  if (c.pipe) {
    s.walls = fluid::make_wall_forcing(s.fluid.box, wall_points(c), c.pipe->forcing_iterations,
                                       c.pipe->flux_correction);
  }
  s.membranes.viscosity = c.fluid.viscosity_membrane;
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
  fluid::step(s.fluid);  // 3. Eqs. 5-16 with F
  lap(&StepTimes::fluid);
  if (cells) {  // 2. U_j from u(t) (now in `next`) and V + F
    coupling::interpolate_velocity(s.membranes, s.fluid.next, s.fluid.d,
                                   s.fluid.params.body_force, s.membranes.velocity_alpha);
  }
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
  cp.integers["step"] = s.step;
  cp.integers["nx"] = s.fluid.box.nx;
  cp.integers["ny"] = s.fluid.box.ny;
  cp.integers["nz"] = s.fluid.box.nz;
  cp.integers["cells"] = std::int64_t(s.membranes.cells.size());
  for (int k = 0; k < 5; ++k)
    cp.arrays[field_names[k]].assign(field(s.fluid.now, k)->begin(), field(s.fluid.now, k)->end());
  for (std::size_t k = 0; k < s.membranes.cells.size(); ++k) {
    const coupling::Cell& c = s.membranes.cells[k];
    cp.arrays["cell" + std::to_string(k) + ".x"] = flatten(c.x);
    cp.arrays["cell" + std::to_string(k) + ".velocity"] = flatten(c.velocity);
  }
}

void restore_state(const io::Checkpoint& cp, Simulation& s) {
  const fluid::Box& b = s.fluid.box;
  const std::string where = "checkpoint '" + cp.source.string() + "': ";
  if (cp.integer("nx") != b.nx || cp.integer("ny") != b.ny || cp.integer("nz") != b.nz) {
    throw io::CheckpointError(where + "its box " + std::to_string(cp.integer("nx")) + " x " +
                              std::to_string(cp.integer("ny")) + " x " +
                              std::to_string(cp.integer("nz")) + " is not the case's");
  }
  if (cp.integer("cells") != std::int64_t(s.membranes.cells.size())) {
    throw io::CheckpointError(where + "it holds " + std::to_string(cp.integer("cells")) +
                              " cells, the case " + std::to_string(s.membranes.cells.size()));
  }
  for (int k = 0; k < 5; ++k) {
    const std::vector<double>& a = cp.array(field_names[k]);
    if (a.size() != b.size()) throw io::CheckpointError(where + "field sizes do not match");
    field(s.fluid.now, k)->assign(a.begin(), a.end());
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

WallDiagnostics diagnose_wall(const io::Case& c, Simulation& sim, double G, double u_centre) {
  WallDiagnostics w;
  if (!c.pipe) return w;
  const fluid::Fluid& fl = sim.fluid;
  const auto [cy, cz] = axis_of(c);
  const std::vector<double> u = fluid::line_through(fl.box, fl.now.ux, fl.box.nx / 2, cy, cz, 'y');
  std::vector<double> coord(u.size());
  for (std::size_t j = 0; j < u.size(); ++j)
    coord[j] = double(j);
  const double half = 0.5 * geometry::size_at(io::make_pipe(c), fl.box.nx / 2);
  const fluid::ParabolaFit fit = fluid::fit_parabola(coord, u, cy, 0.7 * half);
  w.curvature = fit.curvature;
  if (c.pipe->shape == geometry::PipeShape::circular) {
    w.hydraulic_radius = fit.radius;
  } else {
    const double per_unit = fluid::duct_centreline(G, c.fluid.viscosity_outer, 1.0, 1.0);
    w.hydraulic_radius = 0.5 * std::sqrt(u_centre / per_unit);  // half the fitted side
  }
  w.wall_slip = fluid::wall_slip(*sim.walls, fl.now) / std::abs(u_centre);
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
// phi, the largest Gamma and axial velocity of each cell, the snapshots written so far.
struct Record {
  double phi_initial = 0;
  std::vector<double> max_gamma, max_ux;
  std::vector<double> snapshots;  // steps
};

void save_record(const Record& r, io::Checkpoint& cp) {
  cp.arrays["record.phi_initial"] = {r.phi_initial};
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
  return r;
}

std::vector<std::string> series_columns(std::size_t cells) {
  std::vector<std::string> cols = {"step", "t_star", "flow_rate"};
  for (std::size_t k = 0; k < cells; ++k) {
    for (const char* q :
         {"x", "y", "z", "ux", "uy", "uz", "dx", "dy", "dz", "gamma", "area", "volume"})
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
        sim_(make_simulation(c)),
        der_(derive(c, sim_.fluid.box)),
        scaled_(io::scaled(c)) {}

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
    io::write_checkpoint(opt_.out_dir / checkpoint_name, cp);
  }
  void log_start() const;
  void write_summary(const std::string& status, const std::string& failure, double wall);

  const io::Case& c_;
  const RunOptions& opt_;
  std::ostream& log_;
  std::ostream& err_;
  Simulation sim_;
  Derived der_;
  io::Case scaled_;
  Record rec_;
};

std::vector<coupling::CellState> Runner::cell_states() const {
  std::vector<coupling::CellState> out;
  for (const coupling::Cell& cell : sim_.membranes.cells)
    out.push_back(coupling::measure(cell));
  return out;
}

std::vector<double> Runner::series_row(const std::vector<coupling::CellState>& cells) const {
  std::vector<double> row = {double(sim_.step), t_star(sim_.step),
                             fluid::flow_rate(sim_.fluid, sim_.fluid.box.nx / 2)};
  for (const coupling::CellState& st : cells) {
    row.insert(row.end(), {st.centroid.x, st.centroid.y, st.centroid.z, st.velocity.x,
                           st.velocity.y, st.velocity.z, st.extent.x, st.extent.y, st.extent.z,
                           st.gamma, st.area, st.volume});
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
  const fluid::Fluid& fl = sim_.fluid;
  const std::string at = " at step " + std::to_string(sim_.step);
  const double umax = fluid::max_speed(fl);
  if (!(umax <= speed_limit)) {
    return (std::isfinite(umax) ? "velocity above the lattice limit 0.1"
                                : "non-finite value in the fluid fields") +
           at + ", first at " + describe_bad_node(fl, speed_limit);
  }
  const double drift = std::abs(fluid::total_phi(fl) - rec_.phi_initial) / rec_.phi_initial;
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
  const std::string fluid_file = numbered("fluid", step, "vti");
  io::write_file_atomic(
      opt_.out_dir / fluid_file,
      io::image_data_vti(sim_.fluid.box, sim_.fluid.now, sim_.fluid.membrane.flagged));
  if (!sim_.membranes.cells.empty()) {
    io::write_file_atomic(opt_.out_dir / numbered("cell", step, "vtp"), cells_vtp(sim_.membranes));
  }
  rec_.snapshots.push_back(double(step));
  std::vector<io::SeriesEntry> entries;
  for (double s : rec_.snapshots) {
    entries.push_back({s, numbered("fluid", long(s), "vti"), 0});
    if (!sim_.membranes.cells.empty()) entries.push_back({s, numbered("cell", long(s), "vtp"), 1});
  }
  io::write_file_atomic(opt_.out_dir / "series.pvd", io::collection_pvd(entries));
}

io::Checkpoint Runner::checkpoint() const {
  io::Checkpoint cp;
  save_state(sim_, cp);
  save_record(rec_, cp);
  cp.texts["case"] = io::to_toml(c_);
  cp.texts["version"] = version;
  return cp;
}

void Runner::log_start() const {
  const fluid::Box& box = sim_.fluid.box;
  log_ << "rbcflow " << version << ": " << opt_.case_label << "\n"
       << "  box " << box.nx << " x " << box.ny << " x " << box.nz << " (" << box.size()
       << " nodes, " << box.live_nodes() << " carry flow), " << c_.run.steps << " steps, "
       << omp_get_max_threads() << " threads\n";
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
  if (opt_.restart) log_ << "  continuing from step " << sim_.step << "\n";
  log_ << "  output: " << opt_.out_dir.string() << "\n";
}

void Runner::write_summary(const std::string& status, const std::string& failure, double wall) {
  const fluid::Fluid& fl = sim_.fluid;
  const fluid::Box& box = fl.box;
  const int xm = box.nx / 2;
  const auto [cy, cz] = axis_of(c_);
  const double u_centre = fluid::axis_velocity(box, fl.now, xm, cy, cz);
  const long done = sim_.step - (opt_.restart ? opt_.restart->integer("step") : 0);
  nlohmann::json s;
  s["version"] = version;
  s["status"] = status;
  if (!failure.empty()) s["failure"] = failure;
  s["steps_requested"] = c_.run.steps;
  s["steps_done"] = sim_.step;
  if (opt_.restart) s["restarted_from_step"] = opt_.restart->integer("step");
  s["wall_time_s"] = wall;
  s["mlups"] = wall > 0 ? double(box.size()) * double(done) / wall / 1e6 : 0.0;
  s["threads"] = omp_get_max_threads();
  s["nodes"] = box.size();
  s["fluid_nodes"] = box.live_nodes();
  s["phi_min"] = der_.coexistence.phi_min;
  s["phi_max"] = der_.coexistence.phi_max;
  s["similarity_factor"] = c_.similarity.factor;
  s["pressure_drop_run"] = scaled_.fluid.pressure_drop;
  s["pressure_gradient"] = der_.pressure_gradient;
  s["u_max_poiseuille"] = number_or_null(der_.u_max);
  s["channel_width"] = der_.width;
  s["t_star_length"] = der_.length;
  s["t_star"] = number_or_null(t_star(sim_.step));
  s["u_centerline"] = number_or_null(u_centre);
  s["flow_rate"] = number_or_null(fluid::flow_rate(fl, xm));
  if (c_.pipe) {
    const WallDiagnostics w = diagnose_wall(scaled_, sim_, der_.pressure_gradient, u_centre);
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
        {"max_gamma", number_or_null(rec_.max_gamma[k])},
        {"final_ux", number_or_null(st.velocity.x)},
        {"max_ux", number_or_null(rec_.max_ux[k])},
        {"final_ux_over_u_max", number_or_null(st.velocity.x / der_.u_max)},
        {"re", number_or_null(st.velocity.x * cs.diameter / c_.fluid.viscosity_inner)},
        {"capillary_number", number_or_null(capillary_number(scaled_, k, der_.u_max))},
        {"centroid", {st.centroid.x, st.centroid.y, st.centroid.z}},
        {"volume_drift", number_or_null(st.volume - 1.0)},
        {"area_drift", number_or_null(st.area - 1.0)},
    });
  }
  s["cells"] = cells;
  const double phi_final = fluid::total_phi(fl);
  s["phi_total_initial"] = rec_.phi_initial;
  s["phi_total_final"] = number_or_null(phi_final);
  s["phi_drift_relative"] =
      number_or_null(std::abs(phi_final - rec_.phi_initial) / rec_.phi_initial);
  io::write_file_atomic(opt_.out_dir / "summary.json", s.dump(2) + "\n");
}

int Runner::run() {
  const fluid::Box& box = sim_.fluid.box;
  const std::size_t ncells = sim_.membranes.cells.size();
  StopSignals signals;
  const std::vector<std::string> columns = series_columns(ncells);
  std::optional<io::CsvAppender> series;
  if (opt_.restart) {  // everything that can refuse the checkpoint comes before any write
    restore_state(*opt_.restart, sim_);
    rec_ = restore_record(*opt_.restart, ncells);
    // Rows up to the checkpoint on the output grid: a last row off the grid (a run that ended
    // there) is not one the uninterrupted run would have.
    const long kept = sim_.step - sim_.step % c_.run.output_every;
    series.emplace(io::CsvAppender::resume(opt_.out_dir / "timeseries.csv", columns, double(kept)));
    io::write_file_atomic(opt_.out_dir / "case.toml", io::to_toml(c_));
  } else {
    io::ensure_directory(opt_.out_dir);
    io::write_file_atomic(opt_.out_dir / "case.toml", io::to_toml(c_));
    rec_.phi_initial = fluid::total_phi(sim_.fluid);
    rec_.max_gamma.assign(ncells, -std::numeric_limits<double>::infinity());
    rec_.max_ux = rec_.max_gamma;
    series.emplace(opt_.out_dir / "timeseries.csv", columns);
  }
  if (!opt_.quiet) log_start();
  if (!opt_.restart) {
    series->row(series_row(cell_states()));
    if (c_.run.snapshot_every > 0) snapshot();
  }

  io::Checkpoint last_good = checkpoint();
  Progress progress(opt_.progress && !opt_.quiet, sim_.step, c_.run.steps, double(box.size()));
  std::string failure, status = "completed";
  const auto start = std::chrono::steady_clock::now();
  const long first = sim_.step;
  const auto every = [&](long n) { return n > 0 && sim_.step % n == 0; };
  try {
    while (sim_.step < c_.run.steps) {
      time_step(sim_);
      failure = cells_in_box(sim_);
      if (!failure.empty()) break;
      const bool output_step = every(c_.run.output_every) || sim_.step == c_.run.steps;
      const bool snapshot_step = every(c_.run.snapshot_every);
      const bool checkpoint_step = every(c_.run.checkpoint_every);
      const bool stop = stop_signal != 0;
      if (output_step || snapshot_step || checkpoint_step || stop) {
        const std::vector<coupling::CellState> cells = cell_states();
        failure = health(cells);  // never write a bad state
        if (!failure.empty()) break;
        if (output_step) {  // the maxima of the rows, so that a restart samples the same steps
          series->row(series_row(cells));
          for (std::size_t k = 0; k < ncells; ++k) {
            rec_.max_gamma[k] = std::max(rec_.max_gamma[k], cells[k].gamma);
            rec_.max_ux[k] = std::max(rec_.max_ux[k], cells[k].velocity.x);
          }
        }
        if (snapshot_step) snapshot();
        last_good = checkpoint();
        if (checkpoint_step) write_checkpoint(last_good);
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
  if (!failure.empty()) {
    write_checkpoint(last_good);  // the last state that passed the checks
    write_summary("failed", failure, wall);
    err_ << "rbcflow: run failed: " << failure << "; the last good state (step "
         << last_good.integer("step") << ") is in " << ckpt.string() << "\n";
    return 1;
  }
  write_checkpoint(last_good);
  if (status == "interrupted") {
    write_summary(status, "", wall);
    err_ << "rbcflow: interrupted by " << (stop_signal == SIGINT ? "SIGINT" : "SIGTERM")
         << " at step " << sim_.step << "; continue with: rbcflow run --restart " << ckpt.string()
         << "\n";
    return 1;
  }
  if (c_.output.profiles) {
    const auto [cy, cz] = axis_of(c_);
    const int xm = box.nx / 2;
    io::write_file_atomic(opt_.out_dir / "profile_y.csv",
                          io::profile_csv(box, sim_.fluid.now, 'y', xm, cy, cz));
    io::write_file_atomic(opt_.out_dir / "profile_z.csv",
                          io::profile_csv(box, sim_.fluid.now, 'z', xm, cy, cz));
  }
  write_summary(status, "", wall);
  if (!opt_.quiet) {
    const double mlups = wall > 0 ? double(box.size()) * double(sim_.step - first) / wall / 1e6 : 0;
    const auto [cy, cz] = axis_of(c_);
    log_ << "  done: " << sim_.step << " steps in "
         << io::format_number(std::round(wall * 100) / 100) << " s ("
         << io::format_number(std::round(mlups * 100) / 100) << " MLUPS), centreline u = "
         << io::format_number(fluid::axis_velocity(box, sim_.fluid.now, box.nx / 2, cy, cz))
         << " (analytic " << io::format_number(der_.u_max) << ")\n";
    for (std::size_t k = 0; k < ncells; ++k) {
      const coupling::CellState st = coupling::measure(sim_.membranes.cells[k]);
      log_ << "  cell " << k << ": Gamma " << io::format_number(st.gamma) << " (max "
           << io::format_number(rec_.max_gamma[k]) << "), u " << io::format_number(st.velocity.x)
           << " = " << io::format_number(st.velocity.x / der_.u_max) << " U_max, volume "
           << io::format_number(st.volume) << ", area " << io::format_number(st.area) << "\n";
    }
  }
  return 0;
}

}  // namespace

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
