// Relaxation: plain gradient descent on E (X += step F) brings an inflated and stretched cell
// back to its reference volume and area; without bending it can be caught in a folded state.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "cells.hpp"
#include "membrane/energy.hpp"

using membrane::Shape;
using membrane::Vec3;
using membrane_test::cell_center;

namespace {

struct Relaxed {
  int iterations;
  double energy_start, energy_end;
  double volume_error, area_error;  // relative to V0 and A0
  int concave_edges, concave_edges_reference;
};

int count_concave(const std::vector<double>& dihedral) {
  return int(std::count_if(dihedral.begin(), dihedral.end(), [](double t) { return t < 0; }));
}

// From x0 with lengths scaled by 1.1, then by 1.2 along y (n = 3, random spring moduli), with
// or without the bending term (k_b = K/2). The step is 0.1 l0^2/K for the shortest spring and
// the stiffest modulus (0.3 diverges). Stops when E has fallen by 1e-12, or by less than 1e-10
// of itself over 2000 steps (caught in a local minimum), or after 60000 steps.
Relaxed relax(Shape shape, bool bending) {
  membrane_test::Cell c = membrane_test::make_cell(shape, 3, true);
  if (!bending) c.el.moduli.bending = 0;
  std::vector<Vec3> x = c.x0;
  for (Vec3& p : x) {
    p = cell_center + 1.1 * (p - cell_center);
    p.y = cell_center.y + 1.2 * (p.y - cell_center.y);
  }
  const double l0 = *std::min_element(c.el.length0.begin(), c.el.length0.end());
  const double k_max = *std::max_element(c.el.spring_modulus.begin(), c.el.spring_modulus.end());
  const double step = 0.1 * l0 * l0 / k_max;
  std::vector<Vec3> f(x.size());
  Relaxed r{};
  r.energy_start = membrane::compute_forces(c.mesh, c.el, x, f).total();
  double energy = r.energy_start, energy_before = energy;
  for (r.iterations = 1; r.iterations <= 60000; ++r.iterations) {
    for (std::size_t v = 0; v < x.size(); ++v)
      x[v] += step * f[v];
    const double next = membrane::compute_forces(c.mesh, c.el, x, f).total();
    EXPECT_LE(next, energy * (1 + 1e-12)) << "E must not rise, step " << r.iterations;
    energy = next;
    if (energy < 1e-12 * r.energy_start) break;
    if (r.iterations % 2000 == 0) {
      if (energy_before - energy < 1e-10 * energy) break;
      energy_before = energy;
    }
  }
  r.energy_end = energy;
  r.volume_error = membrane::volume(c.mesh, x) / c.el.volume0 - 1;
  r.area_error = membrane::area(c.mesh, x) / c.el.area0 - 1;
  r.concave_edges = count_concave(membrane::dihedral_angles(c.mesh, x));
  r.concave_edges_reference = count_concave(c.el.dihedral0);
  std::printf(
      "%s, %s: %d steps, E %.3e -> %.3e, volume error %.1e, area error %.1e, concave edges %d "
      "(reference %d)\n",
      std::string(to_string(shape)).c_str(), bending ? "with bending" : "paper's energy",
      r.iterations, r.energy_start, r.energy_end, r.volume_error, r.area_error, r.concave_edges,
      r.concave_edges_reference);
  return r;
}

}  // namespace

TEST(Relaxation, WithBendingReturnsToTheReferenceVolumeAndArea) {
  for (const Shape shape : {Shape::biconcave, Shape::sphere}) {
    const Relaxed r = relax(shape, true);
    EXPECT_LT(std::abs(r.volume_error), 1e-3);
    EXPECT_LT(std::abs(r.area_error), 1e-3);
    EXPECT_LT(r.energy_end, 1e-12 * r.energy_start * 1.0001);
    EXPECT_EQ(r.concave_edges, r.concave_edges_reference);
  }
}

// The paper's energy (Eq. 2, no bending) restores the area, but the descent can end in a local
// minimum: folds (concave edges where the reference has none) that cost almost no stretching, held
// closed by the volume term because opening them would compress springs. This records the size
// of the effect; the bending term removes it (the test above).
TEST(Relaxation, PaperEnergyAloneRestoresTheAreaButCanKeepFolds) {
  for (const Shape shape : {Shape::biconcave, Shape::sphere}) {
    const Relaxed r = relax(shape, false);
    EXPECT_LT(std::abs(r.area_error), 1e-3);
    EXPECT_LT(std::abs(r.volume_error), 0.02);
    EXPECT_LT(r.energy_end, 1e-5 * r.energy_start);
  }
}
