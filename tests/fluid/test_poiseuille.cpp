// Plane Poiseuille between half-way bounce-back walls (model.md §3), against the exact profile.
#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>

#include "../precision/tolerance.hpp"
#include "fluid/analytic.hpp"
#include "fluid/two_phase.hpp"
#include "steady.hpp"

using namespace fluid;
using testing_support::profile_y;
using testing_support::run_to_steady;

namespace {

constexpr double mu = 0.1;
constexpr double G = 1e-5;  // pressure gradient

FluidParams single_phase(double pressure_drop, std::array<double, 3> force) {
  FluidParams p;
  p.mu_outer = p.mu_inner = mu;
  p.pressure_drop = pressure_drop;
  p.body_force = force;
  p.coexistence = maxwell_construction(p.phase);
  return p;
}

double poiseuille_error(int H) {
  const Box box(4, H, 1, Face::wall, Face::periodic);
  Fluid fl(box, single_phase(G * box.nx, {0, 0, 0}));
  run_to_steady(fl, 1e-11, 400000);
  std::vector<double> exact;
  for (int y = 0; y < H; ++y)
    exact.push_back(plane_poiseuille(G, mu, H, y));
  return l2_error(profile_y(fl), exact);
}

}  // namespace

TEST(Poiseuille, PressureDrivenConvergesToTheExactProfile) {
  const double e16 = poiseuille_error(16);
  const double e32 = poiseuille_error(32);
  RecordProperty("l2_error_16", std::to_string(e16));
  RecordProperty("l2_error_32", std::to_string(e32));
  std::printf("plane Poiseuille, mu = 0.1: L2 error %.3e at 16 nodes, %.3e at 32 nodes\n", e16,
              e32);
  EXPECT_LT(e16, 5e-3);
  EXPECT_LT(e32, 5e-3);
  EXPECT_LT(e32, e16);
}

TEST(Poiseuille, BodyForceGivesTheSameProfileAsThePressureDrop) {
  const Box box(4, 16, 1, Face::wall, Face::periodic);
  Fluid by_pressure(box, single_phase(G * box.nx, {0, 0, 0}));
  Fluid by_force(box, single_phase(0.0, {G, 0, 0}));
  run_to_steady(by_pressure, 1e-13, 400000);
  run_to_steady(by_force, 1e-13, 400000);
  const double diff = l2_error(profile_y(by_pressure), profile_y(by_force));
  std::printf("pressure drop against body force: relative L2 difference %.3e\n", diff);
  // In single the two steady states are float's, each within its round-off: 1.8e-6 measured.
  EXPECT_LT(diff, rbcflow_test::tolerance(1e-8, 1e-5));
}

TEST(Poiseuille, WallsAlongZGiveTheSameProfileAsWallsAlongY) {
  const Box by(4, 12, 1, Face::wall, Face::periodic), bz(4, 1, 12, Face::periodic, Face::wall);
  Fluid fy(by, single_phase(0.0, {G, 0, 0})), fz(bz, single_phase(0.0, {G, 0, 0}));
  for (int i = 0; i < 3000; ++i) {
    step(fy);
    step(fz);
  }
  for (int j = 0; j < 12; ++j) {
    const double u = fy.now.ux[by.index(1, j, 0)];
    // The summation order differs. In single a float ulp (7e-8 of u measured): the finite
    // differences are summed in float (lattice/real.hpp).
    EXPECT_NEAR(u, fz.now.ux[bz.index(1, 0, j)], rbcflow_test::tolerance(1e-13, 5e-7) * u) << j;
  }
}

TEST(Poiseuille, SquareDuctCentrelineConvergesToTheSeriesSolution) {
  auto error = [](int L) {  // L odd: a node on the axis
    const Box box(2, L, L, Face::wall, Face::wall);
    Fluid fl(box, single_phase(0.0, {G, 0, 0}));
    run_to_steady(fl, 1e-11, 400000);
    return std::abs(fl.now.ux[box.index(0, L / 2, L / 2)] / duct_centreline(G, mu, L, L) - 1);
  };
  const double e11 = error(11), e21 = error(21);
  std::printf("square duct: centreline error %.3e at side 11, %.3e at side 21 (order %.2f)\n", e11,
              e21, std::log(e11 / e21) / std::log(21.0 / 11.0));
  EXPECT_LT(e21, 5e-3);
  EXPECT_LT(e21, e11 / 2.5);  // second order would give (21/11)^2 = 3.6
}

TEST(Fluid, OneAndTwoThreadsGiveIdenticalFields) {
  const Box box(6, 10, 7, Face::wall, Face::wall);
  auto run = [&](int threads) {
    omp_set_num_threads(threads);
    FluidParams p = single_phase(4e-4, {1e-6, 2e-6, 0});
    p.mu_inner = 0.01;
    Fluid fl(box, p);
    for (std::size_t n = 0; n < box.size(); ++n)  // a wavy interface: all terms are active
      fl.now.phi[n] =
          interface_profile(p.coexistence, double(n % 10) - 4.5 + std::sin(0.3 * double(n)));
    for (int i = 0; i < 50; ++i)
      step(fl);
    return fl.now;
  };
  const int before = omp_get_max_threads();
  const Fields one = run(1), two = run(2);
  omp_set_num_threads(before);
  for (std::size_t n = 0; n < box.size(); ++n) {
    ASSERT_EQ(one.phi[n], two.phi[n]);
    ASSERT_EQ(one.p[n], two.p[n]);
    ASSERT_EQ(one.ux[n], two.ux[n]);
    ASSERT_EQ(one.uy[n], two.uy[n]);
    ASSERT_EQ(one.uz[n], two.uz[n]);
  }
}
