// The generalised winding number of a cell's surface: 1 inside, 0 outside, for the sphere and
// the biconcave disk, including the dimple just outside the surface on the thin axis.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <vector>

#include "cells.hpp"
#include "membrane/mesh.hpp"
#include "membrane/shape.hpp"

using membrane::Shape;
using membrane::Vec3;
using membrane_test::cell_center;
using membrane_test::cell_diameter;

namespace {

std::vector<Vec3> random_directions(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::vector<Vec3> d;
  for (int k = 0; k < count; ++k)
    d.push_back(membrane::normalized(Vec3{g(rng), g(rng), g(rng)}));
  return d;
}

}  // namespace

// Inside: half the radius from the centre (for the disk, in its mid-plane, where it is thickest);
// outside: 2 D0 from the centre, in any direction.
TEST(Winding, OneInsideZeroOutside) {
  const double d = cell_diameter;
  for (int n : {2, 3}) {
    const membrane::Mesh mesh = membrane::octahedron_sphere(n);
    const auto sphere = membrane::make_shape(mesh, Shape::sphere, d, cell_center);
    const auto disk = membrane::make_shape(mesh, Shape::biconcave, d, cell_center, {1, 0, 0});
    double worst = 0;
    for (const Vec3& u : random_directions(50, 3)) {
      const double ins = membrane::winding_number(mesh, sphere, cell_center + 0.25 * d * u);
      const double out_s = membrane::winding_number(mesh, sphere, cell_center + 2 * d * u);
      const double out_d = membrane::winding_number(mesh, disk, cell_center + 2 * d * u);
      EXPECT_NEAR(ins, 1.0, 1e-12);
      EXPECT_NEAR(out_s, 0.0, 1e-12);
      EXPECT_NEAR(out_d, 0.0, 1e-12);
      worst = std::max({worst, std::abs(ins - 1), std::abs(out_s), std::abs(out_d)});
      // The disk's mid-plane is y-z (thin axis x).
      const Vec3 in_plane = membrane::normalized(Vec3{0, u.y, u.z});
      for (double r : {0.0, 0.25, 0.4}) {
        const double w = membrane::winding_number(mesh, disk, cell_center + r * d * in_plane);
        EXPECT_NEAR(w, 1.0, 1e-12) << r;
        worst = std::max(worst, std::abs(w - 1));
      }
    }
    std::printf("n = %d: largest deviation from 0 or 1: %.1e\n", n, worst);
  }
}

// The disk is 0.1035 D0 thick at its centre and 0.3281 D0 on the rim: on the thin axis, a point
// beyond the centre's surface (at 0.06 D0, the surface at 0.0518 D0) lies in the dimple, outside
// the cell, though well within the rim's thickness; a point at 0.04 D0 is inside.
TEST(Winding, TheDimpleIsOutsideTheBiconcaveDisk) {
  const double d = cell_diameter;
  const membrane::Mesh mesh = membrane::octahedron_sphere(3);
  for (const Vec3& axis : {Vec3{1, 0, 0}, Vec3{0.3, -0.5, 0.8}}) {
    const auto disk = membrane::make_shape(mesh, Shape::biconcave, d, cell_center, axis);
    const Vec3 a = membrane::normalized(axis);
    for (double side : {1.0, -1.0}) {
      const double in = membrane::winding_number(mesh, disk, cell_center + side * 0.04 * d * a);
      const double dimple = membrane::winding_number(mesh, disk, cell_center + side * 0.06 * d * a);
      const double beyond = membrane::winding_number(mesh, disk, cell_center + side * 0.2 * d * a);
      EXPECT_NEAR(in, 1.0, 1e-12);
      EXPECT_NEAR(dimple, 0.0, 1e-12);
      EXPECT_NEAR(beyond, 0.0, 1e-12);
    }
  }
}
