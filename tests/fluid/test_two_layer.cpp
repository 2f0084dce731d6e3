// Two-phase checks: a flat interface at rest, two-layer Poiseuille flow, a fluid at rest.
#include <gtest/gtest.h>

#include <cmath>

#include "../precision/tolerance.hpp"
#include "fluid/analytic.hpp"
#include "fluid/two_phase.hpp"
#include "steady.hpp"

using namespace fluid;
using testing_support::profile_y;
using testing_support::run_to_steady;

namespace {

FluidParams two_phase(double mu_outer, double mu_inner, std::array<double, 3> force) {
  FluidParams p;
  p.mu_outer = mu_outer;
  p.mu_inner = mu_inner;
  p.body_force = force;
  p.coexistence = maxwell_construction(p.phase);
  return p;
}

// phi_max below the middle plane y = (ny-1)/2, phi_min above.
void two_layers(Fluid& fl) {
  for (int z = 0; z < fl.box.nz; ++z)
    for (int y = 0; y < fl.box.ny; ++y)
      for (int x = 0; x < fl.box.nx; ++x)
        fl.now.phi[fl.box.index(x, y, z)] =
            interface_profile(fl.params.coexistence, y - 0.5 * (fl.box.ny - 1));
}

// Where phi crosses the mean of phi_min and phi_max along y (linear interpolation).
double interface_position(const Fluid& fl) {
  const Coexistence c = fl.params.coexistence;
  const double mid = 0.5 * (c.phi_min + c.phi_max);
  for (int y = 0; y + 1 < fl.box.ny; ++y) {
    const double a = fl.now.phi[fl.box.index(0, y, 0)], b = fl.now.phi[fl.box.index(0, y + 1, 0)];
    if ((a - mid) * (b - mid) <= 0 && a != b) return y + (a - mid) / (a - b);
  }
  return NAN;
}

}  // namespace

TEST(TwoPhase, FlatInterfaceKeepsItsPlateausPositionAndMass) {
  const Box box(4, 32, 4, Face::wall, Face::periodic);
  Fluid fl(box, two_phase(0.0393, 0.00942, {0, 0, 0}));
  two_layers(fl);
  const double mass0 = total_phi(fl);
  const double pos0 = interface_position(fl);
  for (int i = 0; i < 1000; ++i)
    step(fl);
  const double pos1000 = interface_position(fl);
  for (int i = 0; i < 1000; ++i)
    step(fl);
  const double drift = std::abs(total_phi(fl) - mass0) / mass0;
  const Coexistence c = fl.params.coexistence;
  double worst_inner = 0, worst_outer = 0;
  for (int y = 0; y < 8; ++y) {
    worst_inner = std::max(worst_inner, std::abs(fl.now.phi[box.index(1, y, 1)] / c.phi_max - 1.0));
    worst_outer = std::max(worst_outer,
                           std::abs(fl.now.phi[box.index(1, box.ny - 1 - y, 1)] / c.phi_min - 1.0));
  }
  // The tanh start relaxes once to the (slightly asymmetric) equilibrium profile, which shifts
  // the mid-value crossing by a few hundredths of a node; after that it stays put.
  const double moved = std::abs(interface_position(fl) - pos0);
  const double moving = std::abs(interface_position(fl) - pos1000);
  std::printf(
      "flat interface, 2000 steps: sum(phi) drift %.2e, plateaus %.2e / %.2e, "
      "moved %.3f (%.4f in the last 1000 steps)\n",
      drift, worst_inner, worst_outer, moved, moving);
  // Single: 3.05e-9 with phi's stochastic rounding to float (fluid/rounding.hpp); rounded to the
  // nearest float it drifted 1.3e-6, its slow changes in the plateaus lost at every step.
  EXPECT_LT(drift, rbcflow_test::tolerance(1e-12, 3e-8));
  EXPECT_LT(worst_inner, 0.01);
  EXPECT_LT(worst_outer, 0.01);
  EXPECT_LT(moved, 0.1);
  EXPECT_LT(moving, 0.01);
}

TEST(TwoPhase, TwoLayerPoiseuilleAgainstThePiecewiseParabola) {
  // The paper's ratio mu_B / mu_A = 9.42/39.3, both scaled by 4 to converge faster.
  const double mu_a = 4 * 3.93e-2, mu_b = 4 * 9.42e-3, G = 1e-6;
  const int H = 32;
  const Box box(4, H, 1, Face::wall, Face::periodic);
  Fluid fl(box, two_phase(mu_a, mu_b, {G, 0, 0}));
  two_layers(fl);  // inner fluid B (mu_b) below
  run_to_steady(fl, 1e-10, 600000);
  std::vector<double> exact;
  for (int y = 0; y < H; ++y)
    exact.push_back(two_layer_poiseuille(G, mu_b, mu_a, H, 15.5, y));
  const double e = l2_error(profile_y(fl), exact);
  std::printf("two-layer Poiseuille, ratio 9.42/39.3: L2 error %.3e\n", e);
  EXPECT_LT(e, 0.05);
}

TEST(TwoPhase, FluidAtRestStaysExactlyAtRest) {
  const Box box(6, 10, 8, Face::wall, Face::wall);
  Fluid uniform(box, two_phase(0.0393, 0.00942, {0, 0, 0}));
  Fluid layered(box, two_phase(0.0393, 0.00942, {0, 0, 0}));
  two_layers(layered);
  for (int i = 0; i < 300; ++i) {
    step(uniform);
    step(layered);
  }
  for (const Fluid* f : {&uniform, &layered}) {
    for (std::size_t n = 0; n < box.size(); ++n) {
      ASSERT_EQ(f->now.ux[n], 0.0);
      ASSERT_EQ(f->now.uy[n], 0.0);
      ASSERT_EQ(f->now.uz[n], 0.0);
      ASSERT_EQ(f->now.p[n], 0.0);
    }
  }
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x)
        ASSERT_EQ(uniform.now.phi[box.index(x, y, z)], real(uniform.params.coexistence.phi_min));
}
