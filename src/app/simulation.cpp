#include "app/simulation.hpp"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <ostream>
#include <vector>

#include "app/progress.hpp"
#include "app/version.hpp"
#include "fluid/analytic.hpp"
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

// Mean of u_x over the node(s) nearest the centre of the cross-section at x.
double centreline_velocity(const fluid::Fluid& fl, int x) {
  const fluid::Box& b = fl.box;
  const int y0 = (b.ny - 1) / 2, y1 = b.ny / 2, z0 = (b.nz - 1) / 2, z1 = b.nz / 2;
  return 0.25 * (fl.now.ux[b.index(x, y0, z0)] + fl.now.ux[b.index(x, y1, z0)] +
                 fl.now.ux[b.index(x, y0, z1)] + fl.now.ux[b.index(x, y1, z1)]);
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

Derived derive(const io::Case& c) {
  Derived d{};
  d.coexistence = fluid::maxwell_construction(phase_params(c));
  d.pressure_gradient = c.fluid.pressure_drop / c.lattice.nx + c.fluid.body_force[0];
  const fluid::Box box(c.lattice.nx, c.lattice.ny, c.lattice.nz, face(c.boundary.y),
                       face(c.boundary.z));
  d.u_max = fluid::channel_centreline(box, d.pressure_gradient, c.fluid.viscosity_outer);
  d.width = fluid::channel_width(box);
  d.nodes = double(box.size());
  d.memory_bytes = d.nodes * memory_per_node();
  return d;
}

fluid::Fluid make_fluid(const io::Case& c) {
  const fluid::Box box(c.lattice.nx, c.lattice.ny, c.lattice.nz, face(c.boundary.y),
                       face(c.boundary.z));
  fluid::FluidParams p;
  p.mu_outer = c.fluid.viscosity_outer;
  p.mu_inner = c.fluid.viscosity_inner;
  p.pressure_drop = c.fluid.pressure_drop;
  p.body_force = c.fluid.body_force;
  p.phase = phase_params(c);
  p.coexistence = fluid::maxwell_construction(p.phase);
  fluid::Fluid fl(box, p);
  initialise_phase(c, fl);
  return fl;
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

int run(const io::Case& c, const RunOptions& opt, std::ostream& log, std::ostream& err) {
  const Derived der = derive(c);
  fluid::Fluid fl = make_fluid(c);
  const fluid::Box& box = fl.box;
  const int xm = box.nx / 2;

  io::ensure_directory(opt.out_dir);
  io::write_file_atomic(opt.out_dir / "case.toml", io::to_toml(c));

  if (!opt.quiet) {
    log << "rbcflow " << version << ": " << opt.case_label << "\n"
        << "  box " << box.nx << " x " << box.ny << " x " << box.nz << " (" << box.size()
        << " nodes), " << c.run.steps << " steps, " << omp_get_max_threads() << " threads\n"
        << "  output: " << opt.out_dir.string() << "\n";
  }

  // t* = m U_max / W (model.md §6); without a cell the channel width W stands for D0.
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
    // The time step (model.md §5; walls and cells join this list in later parts).
    fluid::step(fl);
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
    const int y0 = box.ny / 2, z0 = box.nz / 2;
    io::write_file_atomic(opt.out_dir / "profile_y.csv",
                          io::profile_csv(box, fl.now, 'y', xm, y0, z0));
    io::write_file_atomic(opt.out_dir / "profile_z.csv",
                          io::profile_csv(box, fl.now, 'z', xm, y0, z0));
  }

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
  s["phi_min"] = der.coexistence.phi_min;
  s["phi_max"] = der.coexistence.phi_max;
  s["pressure_gradient"] = der.pressure_gradient;
  s["u_max_poiseuille"] = number_or_null(der.u_max);
  s["channel_width"] = der.width;
  s["t_star"] = number_or_null(double(step) * t_scale);
  s["u_centerline"] = number_or_null(centreline_velocity(fl, xm));
  s["flow_rate"] = number_or_null(fluid::flow_rate(fl, xm));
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
        << " MLUPS), centreline u = " << io::format_number(centreline_velocity(fl, xm))
        << " (analytic " << io::format_number(der.u_max) << ")\n";
  }
  return 0;
}

}  // namespace app
