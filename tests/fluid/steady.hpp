#pragma once
// Test helpers: run a fluid to steady state and read a velocity profile.
#include <algorithm>
#include <cmath>
#include <vector>

#include "fluid/two_phase.hpp"

namespace testing_support {

// Steps in blocks of `block` until u_x changes by less than tol (relative to max |u_x|) over a
// block; returns the number of steps taken.
inline long run_to_steady(fluid::Fluid& fl, double tol, long max_steps, long block = 500) {
  std::vector<double> before = fl.now.ux;
  long steps = 0;
  while (steps < max_steps) {
    for (long i = 0; i < block; ++i)
      fluid::step(fl);
    steps += block;
    double change = 0, scale = 0;
    for (std::size_t n = 0; n < before.size(); ++n) {
      change = std::max(change, std::abs(fl.now.ux[n] - before[n]));
      scale = std::max(scale, std::abs(fl.now.ux[n]));
    }
    if (change <= tol * scale) break;
    before = fl.now.ux;
  }
  return steps;
}

// u_x along y at (x, z).
inline std::vector<double> profile_y(const fluid::Fluid& fl, int x = 0, int z = 0) {
  std::vector<double> u;
  for (int y = 0; y < fl.box.ny; ++y)
    u.push_back(fl.now.ux[fl.box.index(x, y, z)]);
  return u;
}

}  // namespace testing_support
