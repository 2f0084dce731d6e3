#pragma once
// Test helpers: run a fluid to steady state and read a velocity profile.
#include <algorithm>
#include <cmath>
#include <vector>

#include "fluid/two_phase.hpp"

namespace testing_support {

// Calls step() in blocks of `block` until u_x (a field that step() updates) changes by less
// than tol relative to max |u_x| over a block; returns the number of steps taken.
template <class Step>
long run_to_steady(const fluid::Field& ux, Step&& step, double tol, long max_steps,
                   long block = 500) {
  std::vector<double> before(ux.begin(), ux.end());
  long steps = 0;
  while (steps < max_steps) {
    for (long i = 0; i < block; ++i)
      step();
    steps += block;
    double change = 0, scale = 0;
    for (std::size_t n = 0; n < before.size(); ++n) {
      change = std::max(change, std::abs(ux[n] - before[n]));
      scale = std::max(scale, std::abs(double(ux[n])));
    }
    if (change <= tol * scale) break;
    before.assign(ux.begin(), ux.end());
  }
  return steps;
}

inline long run_to_steady(fluid::Fluid& fl, double tol, long max_steps, long block = 500) {
  return run_to_steady(
      fl.now.ux, [&] { fluid::step(fl); }, tol, max_steps, block);
}

// u_x along y at (x, z).
inline std::vector<double> profile_y(const fluid::Fluid& fl, int x = 0, int z = 0) {
  std::vector<double> u;
  for (int y = 0; y < fl.box.ny; ++y)
    u.push_back(fl.now.ux[fl.box.index(x, y, z)]);
  return u;
}

}  // namespace testing_support
