#include "app/simulation.hpp"

#include <omp.h>

#include <array>
#include <chrono>
#include <cmath>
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
  // Fields now + next (5 each) and the 14 derived fields, in double precision.
  return (2 * 5 + 14) * sizeof(double);
}

Derived derive(const io::Case& c, const fluid::Box& box) {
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

Simulation make_simulation(const io::Case& c) {
  Simulation s{make_fluid(c), std::nullopt};
  if (c.pipe)
    s.walls = fluid::make_wall_forcing(s.fluid.box, wall_points(c), c.pipe->forcing_iterations,
                                       c.pipe->flux_correction);
  return s;
}

void time_step(Simulation& s) {
  fluid::step(s.fluid);                                           // Eqs. 5-16: u*
  if (s.walls) fluid::apply_wall_forcing(*s.walls, s.fluid.now);  // Eqs. 17-24: u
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

int run(const io::Case& c, const RunOptions& opt, std::ostream& log, std::ostream& err) {
  Simulation sim = make_simulation(c);
  const Derived der = derive(c, sim.fluid.box);
  const fluid::Fluid& fl = sim.fluid;
  const fluid::Box& box = fl.box;
  const int xm = box.nx / 2;
  const auto [cy, cz] = axis_of(c);

  io::ensure_directory(opt.out_dir);
  io::write_file_atomic(opt.out_dir / "case.toml", io::to_toml(c));

  if (!opt.quiet) {
    log << "rbcflow " << version << ": " << opt.case_label << "\n"
        << "  box " << box.nx << " x " << box.ny << " x " << box.nz << " (" << box.size()
        << " nodes, " << box.live_nodes() << " carry flow), " << c.run.steps << " steps, "
        << omp_get_max_threads() << " threads\n";
    if (c.pipe) {
      log << "  pipe: " << io::to_string(c.pipe->shape) << ", " << der.wall.x.size()
          << " wall points on " << der.wall.rings << " rings\n";
    }
    log << "  output: " << opt.out_dir.string() << "\n";
  }

  // t* = m U_max / W (model.md §6); without a cell the channel width or pipe diameter stands
  // for D0.
  const double t_scale = der.u_max / der.width;
  io::CsvAppender series(opt.out_dir / "timeseries.csv", {"step", "t_star", "flow_rate"});
  series.row({0.0, 0.0, fluid::flow_rate(fl, xm)});
  std::vector<io::SeriesEntry> snapshots;
  auto snapshot = [&](long step) {
    char name[32];
    std::snprintf(name, sizeof name, "fluid_%08ld.vti", step);
    io::write_file_atomic(opt.out_dir / name, io::image_data_vti(box, fl.now));
    snapshots.push_back({double(step), name});
    io::write_file_atomic(opt.out_dir / "series.pvd", io::collection_pvd(snapshots));
  };
  if (c.run.snapshot_every > 0) snapshot(0);

  const double phi_initial = fluid::total_phi(fl);
  Progress progress(opt.progress && !opt.quiet, c.run.steps, double(box.size()));
  std::string failure;
  long step = 0;
  const auto start = std::chrono::steady_clock::now();
  while (step < c.run.steps) {
    time_step(sim);
    ++step;

    const bool output_step = step % c.run.output_every == 0 || step == c.run.steps;
    const bool snapshot_step = c.run.snapshot_every > 0 && step % c.run.snapshot_every == 0;
    if (output_step || snapshot_step) {  // never write a bad state
      const double umax = fluid::max_speed(fl);
      const double drift = std::abs(fluid::total_phi(fl) - phi_initial) / phi_initial;
      if (!(umax <= speed_limit)) {
        failure = (std::isfinite(umax) ? "velocity above the lattice limit 0.1"
                                       : "non-finite value in the fluid fields") +
                  std::string(" at step ") + std::to_string(step) + ", first at " +
                  describe_bad_node(fl, speed_limit);
      } else if (!(drift <= phi_drift_limit)) {
        failure = "sum of phi drifted by " + io::format_number(drift) + " (relative) at step " +
                  std::to_string(step) + ", conservation is broken";
      }
      if (!failure.empty()) break;
    }
    if (output_step) series.row({double(step), double(step) * t_scale, fluid::flow_rate(fl, xm)});
    if (snapshot_step) snapshot(step);
    progress.update(step);
  }
  progress.finish();
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double mlups = wall > 0 ? double(box.size()) * double(step) / wall / 1e6 : 0.0;

  if (failure.empty() && c.output.profiles) {
    io::write_file_atomic(opt.out_dir / "profile_y.csv",
                          io::profile_csv(box, fl.now, 'y', xm, cy, cz));
    io::write_file_atomic(opt.out_dir / "profile_z.csv",
                          io::profile_csv(box, fl.now, 'z', xm, cy, cz));
  }

  const double u_centre = fluid::axis_velocity(box, fl.now, xm, cy, cz);
  nlohmann::json s;
  s["version"] = version;
  s["status"] = failure.empty() ? "completed" : "failed";
  if (!failure.empty()) s["failure"] = failure;
  s["steps_requested"] = c.run.steps;
  s["steps_done"] = step;
  s["wall_time_s"] = wall;
  s["mlups"] = mlups;
  s["threads"] = omp_get_max_threads();
  s["nodes"] = box.size();
  s["fluid_nodes"] = box.live_nodes();
  s["phi_min"] = der.coexistence.phi_min;
  s["phi_max"] = der.coexistence.phi_max;
  s["pressure_gradient"] = der.pressure_gradient;
  s["u_max_poiseuille"] = number_or_null(der.u_max);
  s["channel_width"] = der.width;
  s["t_star"] = number_or_null(double(step) * t_scale);
  s["u_centerline"] = number_or_null(u_centre);
  s["flow_rate"] = number_or_null(fluid::flow_rate(fl, xm));
  if (c.pipe) {
    const WallDiagnostics w = diagnose_wall(c, sim, der.pressure_gradient, u_centre);
    s["wall_points"] = der.wall.x.size();
    s["wall_point_spacing"] = der.wall.contour_spacing;
    s["wall_ring_spacing"] = der.wall.ring_spacing;
    s["profile_curvature"] = number_or_null(w.curvature);
    s["profile_curvature_poiseuille"] = -der.pressure_gradient / (4 * c.fluid.viscosity_outer);
    s["hydraulic_radius"] = number_or_null(w.hydraulic_radius);
    s["wall_slip"] = number_or_null(w.wall_slip);
  }
  const double phi_final = fluid::total_phi(fl);
  s["phi_total_initial"] = phi_initial;
  s["phi_total_final"] = number_or_null(phi_final);
  s["phi_drift_relative"] = number_or_null(std::abs(phi_final - phi_initial) / phi_initial);
  io::write_file_atomic(opt.out_dir / "summary.json", s.dump(2) + "\n");

  if (!failure.empty()) {
    err << "rbcflow: run failed: " << failure << "\n";
    return 1;
  }
  if (!opt.quiet) {
    log << "  done: " << step << " steps in " << io::format_number(std::round(wall * 100) / 100)
        << " s (" << io::format_number(std::round(mlups * 100) / 100)
        << " MLUPS), centreline u = " << io::format_number(u_centre) << " (analytic "
        << io::format_number(der.u_max) << ")\n";
  }
  return 0;
}

}  // namespace app
