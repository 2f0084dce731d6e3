// The viscosity bound of the explicit viscous term (fluid/stability.hpp), checked on the solver.
#include <gtest/gtest.h>

#include <random>

#include "fluid/stability.hpp"
#include "fluid/two_phase.hpp"

using namespace fluid;

namespace {

// Largest |u| after `steps` from random noise of amplitude 1e-6 in a periodic 16^3 box.
double grown(double mu, int steps) {
  const Box box(16, 16, 16, Face::periodic, Face::periodic);
  FluidParams p;
  p.mu_outer = p.mu_inner = mu;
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
