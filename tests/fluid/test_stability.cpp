// The viscosity bound of the explicit viscous term (fluid/stability.hpp), checked on the solver.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <type_traits>
#include <vector>

#include "fluid/stability.hpp"
#include "fluid/two_phase.hpp"
#include "fluid/walls.hpp"
#include "geometry/pipe.hpp"

using namespace fluid;

namespace {

// Largest |u| after `steps` from random noise of amplitude 1e-6 in a periodic 16^3 box.
// With exact_pressure_moment, the flux correction's rest population g^c_1 -= tr S / 4; bulk: the
// bulk viscosity zeta of zeta grad(div u) in V.
double grown(double mu, int steps, bool exact_pressure_moment = false, double bulk = 0.0) {
  const Box box(16, 16, 16, Face::periodic, Face::periodic);
  FluidParams p;
  p.mu_outer = p.mu_inner = mu;
  p.exact_pressure_moment = exact_pressure_moment;
  p.bulk_viscosity = bulk;
  p.coexistence = maxwell_construction(p.phase);
  Fluid fl(box, p);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-1e-6, 1e-6);
  for (std::size_t n = 0; n < box.size(); ++n) {
    fl.now.ux[n] = noise(rng);
    fl.now.uy[n] = noise(rng);
    fl.now.uz[n] = noise(rng);
    fl.now.p[n] = noise(rng);
  }
  for (int i = 0; i < steps; ++i)
    step(fl);
  return max_speed(fl);
}

}  // namespace

TEST(Stability, BoundSeparatesDecayFromGrowth) {
  ASSERT_GT(max_stable_viscosity, 0.70);
  ASSERT_LT(max_stable_viscosity, 0.80);
  const double below = grown(0.70, 300), above = grown(0.80, 300);
  std::printf("noise 1e-6 after 300 steps: %.2e at mu = 0.70, %.2e at mu = 0.80\n", below, above);
  EXPECT_LT(below, 1e-6);
  EXPECT_GT(above, 1e-4);
}

// The exact pressure moment takes the bulk damping of long sound waves away below a viscosity of
// 1/12 (scripts/von_neumann.py --rest-trace 0.25; in this box the analysis gives the mode
// (0, 2 pi / 8, 0) a growth of 1.5 % a step at 0.03, 7500 times in 600 steps; from its share
// of the noise max |u| reaches 5.0e-4). Above the bound, and without the moment, it decays; and
// with the bulk viscosity the flux correction adds below the bound, 3 (1/12 - mu), it decays
// too, while a third of it (the long waves then 1 + (1/12 - mu) k^2 / 2) still grows (15 times
// in 600 steps by the analysis, 900 in 1500).
TEST(Stability, ExactPressureMomentNeedsTheBulkViscosityBelowTheBound) {
  ASSERT_NEAR(min_viscosity_flux_correction, 1.0 / 12, 1e-15);
  const double zeta = flux_correction_bulk_viscosity(0.03);
  ASSERT_NEAR(zeta, 3 * (1.0 / 12 - 0.03), 1e-15);
  EXPECT_EQ(flux_correction_bulk_viscosity(1.0 / 12), 0.0);
  EXPECT_EQ(flux_correction_bulk_viscosity(0.1572), 0.0);  // the default case: unchanged
  const double low = grown(0.03, 600, true), above = grown(0.1, 600, true),
               paper = grown(0.03, 600, false), bulk = grown(0.03, 600, true, zeta),
               third = grown(0.03, 1500, true, zeta / 3);
  std::printf(
      "noise 1e-6 after 600 steps at mu = 0.03: %.2e with the exact pressure moment, %.2e with "
      "it and zeta = %.3f, %.2e with a third of that (1500 steps), %.2e without the moment; %.2e "
      "at mu = "
      "0.1 with it\n",
      low, bulk, zeta, third, paper, above);
  EXPECT_GT(low, 1e-4);
  EXPECT_LT(bulk, 1e-6);
  EXPECT_GT(third, 2e-6);
  EXPECT_LT(above, 1e-6);
  EXPECT_LT(paper, 1e-6);
}

// add_bulk_viscous_force against the Eq. 15 sum taken directly, neighbour by neighbour as
// fd_neighbour gives them (a dead neighbour: the node itself; beyond a box wall: the mirror
// node), in a pipe with dead nodes: V_a += zeta / 20 sum_i c_ia (S_xx + S_yy + S_zz)(x + c_i) at
// every live node, the dead nodes' V left as it was.
TEST(BulkViscousForce, IsEquation15OfTheTraceAtEveryLiveNode) {
  geometry::Pipe pipe;
  pipe.size = 11;
  pipe.cy = pipe.cz = 8.5;
  pipe.period = 12;
  Box box(12, 18, 18, Face::wall, Face::wall);
  box.set_dead(dead_nodes(box, pipe));
  Derived d(box.size());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  for (std::size_t n = 0; n < box.size(); ++n) {
    d.sxx[n] = real(value(rng));
    d.syy[n] = real(value(rng));
    d.szz[n] = real(value(rng));
    d.vx[n] = real(value(rng));
    d.vy[n] = real(value(rng));
    d.vz[n] = real(value(rng));
  }
  std::vector<double> trace(box.size()), vx(box.size()), vy(box.size()), vz(box.size());
  for (std::size_t n = 0; n < box.size(); ++n) {
    trace[n] = double(d.sxx[n]) + double(d.syy[n]) + double(d.szz[n]);
    vx[n] = d.vx[n];
    vy[n] = d.vy[n];
    vz[n] = d.vz[n];
  }
  const double zeta = 0.16;
  add_bulk_viscous_force(box, zeta, d);
  double worst = 0;
  std::size_t live = 0, dead_changed = 0;
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x) {
        const std::size_t n = box.index(x, y, z);
        if (box.is_dead(n)) {
          dead_changed += d.vx[n] != vx[n] || d.vy[n] != vy[n] || d.vz[n] != vz[n];
          continue;
        }
        ++live;
        double t[3] = {0, 0, 0};
        for (int i = 1; i < lattice::Q; ++i) {
          const std::size_t m = fd_neighbour(box, x, y, z, i).m;
          t[0] += lattice::cx[i] * trace[m];
          t[1] += lattice::cy[i] * trace[m];
          t[2] += lattice::cz[i] * trace[m];
        }
        worst = std::max({worst, std::abs(d.vx[n] - (vx[n] + zeta / 20 * t[0])),
                          std::abs(d.vy[n] - (vy[n] + zeta / 20 * t[1])),
                          std::abs(d.vz[n] - (vz[n] + zeta / 20 * t[2]))});
      }
  EXPECT_GT(live, box.nodes() / 2);
  EXPECT_LT(live, box.nodes());  // the pipe has dead nodes
  EXPECT_EQ(dead_changed, 0u);
  const double tolerance = std::is_same_v<real, float> ? 1e-6 : 1e-15;
  EXPECT_LT(worst, tolerance);
}
