// Pressure-driven flow through pipes whose wall is an immersed boundary (model.md §3-4).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "../precision/tolerance.hpp"
#include "app/simulation.hpp"
#include "fluid/analytic.hpp"
#include "fluid/walls.hpp"
#include "steady.hpp"

using testing_support::run_to_steady;

namespace {

// The flow's mirror asymmetry about the constriction's middle, of its peak: round-off, 1e-10 in
// double; in single the fields' float rounding, 7e-8 measured.
constexpr double kAsymmetry = rbcflow_test::tolerance(1e-10, 1e-6);

struct PipeRun {
  io::Case c;
  app::Simulation sim;
  double G;
};

// A case with walls on the box faces, a pipe section given as TOML, run to steady state:
// until u_x changes by less than tol (relative) over `block` steps.
PipeRun steady_pipe(const std::string& lattice, const std::string& pipe, double mu, double dp,
                    double tol, long max_steps, long block = 500) {
  const io::Case c = io::parse_case("[lattice]\n" + lattice +
                                        "\n[fluid]\nviscosity_outer = " + std::to_string(mu) +
                                        "\npressure_drop = " + std::to_string(dp) +
                                        "\n[boundary]\ny = \"wall\"\nz = \"wall\"\n[pipe]\n" + pipe,
                                    "test");
  PipeRun r{c, app::make_simulation(c), dp / c.lattice.nx};
  run_to_steady(
      r.sim.fluid.now.ux, [&] { app::time_step(r.sim); }, tol, max_steps, block);
  return r;
}

struct WallResult {
  double curvature, radius, slip;
};

WallResult circular_pipe(int iterations, bool flux_correction = false) {
  PipeRun r = steady_pipe("nx = 4\nny = 26\nnz = 26",
                          "diameter = 20.4\nforcing_iterations = " + std::to_string(iterations) +
                              (flux_correction ? "\nflux_correction = true" : ""),
                          0.1, 4e-5, 1e-7, 200000);
  const fluid::Fluid& fl = r.sim.fluid;
  const std::vector<double> u = fluid::line_through(fl.box, fl.now.ux, 2, 12.5, 12.5, 'y');
  std::vector<double> y(u.size());
  for (std::size_t j = 0; j < y.size(); ++j)
    y[j] = double(j);
  const fluid::ParabolaFit fit = fluid::fit_parabola(y, u, 12.5, 0.7 * 10.2);
  const double centre = fluid::axis_velocity(fl.box, fl.now, 2, 12.5, 12.5);
  return {fit.curvature, fit.radius, fluid::wall_slip(*r.sim.walls, fl.now) / centre};
}

}  // namespace

TEST(PipeFlow, StraightCircularPipeIsAParabolaInsideTheWall) {
  const WallResult w = circular_pipe(6);
  const double exact = -1e-5 / (4 * 0.1);  // -G / (4 mu)
  std::printf(
      "circular pipe D = 20.4, 6 iterations: curvature %.6e (exact %.6e, %.3f %%), "
      "hydraulic radius %.4f (R - %.3f), slip %.3e\n",
      w.curvature, exact, 100 * (w.curvature / exact - 1), w.radius, 10.2 - w.radius, w.slip);
  EXPECT_NEAR(w.curvature / exact, 1.0, 0.01);
  EXPECT_NEAR(w.radius, 10.2 - 0.55, 0.2);
  EXPECT_LT(w.slip, 0.01);
}

TEST(PipeFlow, MoreForcingIterationsTightenTheWall) {
  const WallResult one = circular_pipe(1), six = circular_pipe(6), twelve = circular_pipe(12);
  std::printf("forcing iterations 1 / 6 / 12: slip %.3e / %.3e / %.3e, radius %.4f / %.4f / %.4f\n",
              one.slip, six.slip, twelve.slip, one.radius, six.radius, twelve.radius);
  EXPECT_GT(one.slip, six.slip);
  EXPECT_GT(six.slip, twelve.slip);
  EXPECT_NEAR(twelve.radius, six.radius, 0.1);
}

// In a straight pipe G is the same in every section, so the flux correction changes nothing.
TEST(PipeFlow, FluxCorrectionLeavesTheStraightPipeAlone) {
  const WallResult plain = circular_pipe(6), corrected = circular_pipe(6, true);
  std::printf(
      "straight pipe, flux correction off / on: curvature %.8e / %.8e, radius %.6f / %.6f\n",
      plain.curvature, corrected.curvature, plain.radius, corrected.radius);
  EXPECT_NEAR(corrected.curvature / plain.curvature, 1.0, 1e-4);
  EXPECT_NEAR(corrected.radius, plain.radius, 1e-3);
}

TEST(PipeFlow, SquareDuctAgainstTheSeriesWithTheMeasuredOffset) {
  const double offset = 10.2 - circular_pipe(6).radius;  // measured on the circular pipe
  PipeRun r = steady_pipe("nx = 4\nny = 30\nnz = 30", "shape = \"square\"\ndiameter = 24.0", 0.1,
                          4e-5, 1e-7, 200000);
  const double u = fluid::axis_velocity(r.sim.fluid.box, r.sim.fluid.now, 2, 14.5, 14.5);
  const double exact = fluid::duct_centreline(r.G, 0.1, 24.0 - 2 * offset, 24.0 - 2 * offset);
  const double nominal = fluid::duct_centreline(r.G, 0.1, 24.0, 24.0);
  std::printf(
      "square duct side 24: centreline %.6e, series with side 24 - 2 x %.3f: %.6e (%.2f %%), "
      "nominal side: %.6e\n",
      u, offset, exact, 100 * (u / exact - 1), nominal);
  EXPECT_NEAR(u / exact, 1.0, 0.02);
}

namespace {

struct ConstrictionFlow {
  double q, q_theory, spread, asymmetry;
};

// The gentle constriction where lubrication theory holds (Dmax = 24.8, Dmin = 16, Lp = Ls = 20).
ConstrictionFlow gentle_constriction(bool flux_correction) {
  const double mu = 0.4, dp = 8e-5 * 8;
  PipeRun r = steady_pipe("nx = 80\nny = 30\nnz = 30",
                          std::string("diameter = 24.8\nflux_correction = ") +
                              (flux_correction ? "true" : "false") +
                              "\n[pipe.constriction]\nstart = 20.0\nhalf_length = 20.0\n"
                              "min_diameter = 16.0",
                          mu, dp, 2e-4, 4000, 250);  // the annulus outside the wall creeps on
                                                     // by 5e-6 per 250 steps: close enough
  const fluid::Fluid& fl = r.sim.fluid;
  const geometry::Pipe pipe = io::make_pipe(r.c);
  double q_min = 1e300, q_max = -1e300;
  for (int x = 0; x < fl.box.nx; ++x) {
    q_min = std::min(q_min, fluid::flow_rate(fl, x));
    q_max = std::max(q_max, fluid::flow_rate(fl, x));
  }
  // Q = dp / int 128 mu / (pi D_h^4) dx with the hydraulic diameter D_h = D - 1.1.
  ConstrictionFlow out{fluid::flow_rate(fl, 40), fluid::lubrication_flow_rate(pipe, dp, mu, 1.1), 0,
                       0};
  out.spread = (q_max - q_min) / out.q;
  // Symmetry about the axis: u_x mirrored in y and in z at the throat.
  double asym = 0, peak = 0;
  for (int z = 0; z < fl.box.nz; ++z)
    for (int y = 0; y < fl.box.ny; ++y) {
      const double a = fl.now.ux[fl.box.index(40, y, z)];
      asym = std::max({asym, std::abs(a - fl.now.ux[fl.box.index(40, 29 - y, z)]),
                       std::abs(a - fl.now.ux[fl.box.index(40, y, 29 - z)])});
      peak = std::max(peak, std::abs(a));
    }
  out.asymmetry = asym / peak;
  std::printf(
      "gentle constriction, flux correction %s: Q %.6e, lubrication %.6e (%.2f %%), flux spread "
      "%.2e, asymmetry %.2e\n",
      flux_correction ? "on" : "off", out.q, out.q_theory, 100 * (out.q / out.q_theory - 1),
      out.spread, out.asymmetry);
  return out;
}

}  // namespace

// The paper's method (p not corrected): lubrication theory and symmetry hold, but the flux of u
// varies along the pipe by the wall force's share (docs/validation.md, "Flux through a
// constriction"); the value is pinned so that a change of it is noticed.
TEST(PipeFlow, GentleConstrictionFollowsLubricationTheory) {
  const ConstrictionFlow f = gentle_constriction(false);
  EXPECT_NEAR(f.q / f.q_theory, 1.0, 0.10);
  EXPECT_LT(f.asymmetry, kAsymmetry);
  EXPECT_GT(f.spread, 0.05);
  EXPECT_LT(f.spread, 0.10);
}

// pipe.flux_correction = true: the same flux through every section within 1 %.
TEST(PipeFlow, FluxCorrectionMakesTheFluxTheSameThroughEverySection) {
  const ConstrictionFlow f = gentle_constriction(true);
  EXPECT_LT(f.spread, 0.01);
  EXPECT_NEAR(f.q / f.q_theory, 1.0, 0.10);
  EXPECT_LT(f.asymmetry, kAsymmetry);
}

// The steep constriction of the built-in default case (the paper's at half resolution: Dmax =
// 24.8, Dmin = 9.6, Lp = 20, Ls = 5), without the cell: lubrication theory gives 2.56 times the
// flow through the throat, and with Sampson's entrance resistance the estimate `rbcflow check`
// prints its passage time from is close (docs/validation.md, "Flow through a constriction,
// estimated"). The flux of u in the wide part is larger by the wall force's share, as in the
// gentle constriction (the paper's method; not asserted here).
TEST(PipeFlow, SteepConstrictionFollowsLubricationWithSampsonsEntrance) {
  const double mu = 0.1572, dp = 1.7432e-3;
  PipeRun r = steady_pipe("nx = 52\nny = 32\nnz = 32",
                          "diameter = 24.8\n[pipe.constriction]\nstart = 20.0\nhalf_length = 5.0\n"
                          "min_diameter = 9.6",
                          mu, dp, 1e-3, 6000, 250);
  const fluid::Fluid& fl = r.sim.fluid;
  const geometry::Pipe pipe = io::make_pipe(r.c);
  const double throat = fluid::flow_rate(fl, 25), wide = fluid::flow_rate(fl, 0);  // Lp + Ls
  const double estimate = fluid::constriction_flow_rate(pipe, dp, mu);
  const double lubrication = fluid::lubrication_flow_rate(pipe, dp, mu);
  std::printf(
      "steep constriction: Q %.6e at the throat, %.6e in the wide part; estimate %.6e (%.1f %% of "
      "the throat's), lubrication alone %.6e (%.2f times)\n",
      throat, wide, estimate, 100 * estimate / throat, lubrication, lubrication / throat);
  EXPECT_NEAR(estimate / throat, 1.0, 0.15);
  EXPECT_GT(lubrication / throat, 2.0);
}

// The flux correction below a viscosity of 1/12 (0.03 here; the paper's own mu_A is 0.0393), in
// the default case's pipe without the cell: without the bulk viscosity it adds there
// (fluid/stability.hpp) this pipe's axial sound waves grew until |u| passed 0.1 at step 1900;
// with it the flow is steady and its flux the same through every section within 3 % (1.9 %
// measured; 2.0 % at mu = 0.09, where none is added), where the paper's method varies by 15 %.
TEST(PipeFlow, FluxCorrectionBelowTheBoundIsSteadyWithItsBulkViscosity) {
  const double mu = 0.03, dp = 8.716e-5;
  const std::string lattice = "nx = 52\nny = 32\nnz = 32";
  const std::string constriction =
      "\n[pipe.constriction]\nstart = 20.0\nhalf_length = 5.0\nmin_diameter = 9.6";
  const auto spread = [](const fluid::Fluid& fl) {
    double q_min = 1e300, q_max = -1e300;
    for (int x = 0; x < fl.box.nx; ++x) {
      q_min = std::min(q_min, fluid::flow_rate(fl, x));
      q_max = std::max(q_max, fluid::flow_rate(fl, x));
    }
    return (q_max - q_min) / fluid::flow_rate(fl, 25);
  };
  PipeRun on = steady_pipe(lattice, "diameter = 24.8\nflux_correction = true" + constriction, mu,
                           dp, 1e-6, 4000, 250);
  const fluid::Fluid& fl = on.sim.fluid;
  EXPECT_NEAR(fl.params.bulk_viscosity, 3 * (1.0 / 12 - mu), 1e-15);
  const double umax = fluid::max_speed(fl);
  PipeRun off = steady_pipe(lattice, "diameter = 24.8" + constriction, mu, dp, 1e-6, 4000, 250);
  std::printf(
      "steep constriction at mu = %.2f, flux correction with bulk viscosity %.3f: max |u| %.3e, "
      "flux spread %.3e; the paper's method: %.3e\n",
      mu, fl.params.bulk_viscosity, umax, spread(fl), spread(off.sim.fluid));
  EXPECT_TRUE(std::isfinite(umax));
  EXPECT_LT(umax, 0.01);
  EXPECT_LT(spread(fl), 0.03);
  EXPECT_GT(spread(off.sim.fluid), 0.10);
}

TEST(PipeFlow, PapersSteepConstrictionRunsStably) {
  const io::Case c = io::parse_case(
      "[lattice]\nnx = 105\nny = 56\nnz = 56\n[fluid]\npressure_drop = 5.5e-4\n"
      "[boundary]\ny = \"wall\"\nz = \"wall\"\n[pipe]\ndiameter = 49.6\n[pipe.constriction]\n"
      "start = 40.0\nhalf_length = 10.0\nmin_diameter = 19.2\n",
      "paper");
  app::Simulation sim = app::make_simulation(c);
  for (int i = 0; i < 60; ++i)
    app::time_step(sim);
  const double umax = fluid::max_speed(sim.fluid);
  std::printf("paper's constriction, 100x the paper's drive, 60 steps: max |u| %.3e\n", umax);
  EXPECT_TRUE(std::isfinite(umax));
  EXPECT_GT(umax, 0.0);
  EXPECT_LT(umax, 0.05);
  EXPECT_LT(fluid::wall_slip(*sim.walls, sim.fluid.now) / umax, 0.05);
}
