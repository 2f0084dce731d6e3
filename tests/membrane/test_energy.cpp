// The energy of Eq. 2 (plus the optional bending energy) and its forces -dE/dX of Eq. 3: zero at
// the reference shape, equal to central finite differences of each term, free of net force and
// torque, unchanged by rigid motions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "cells.hpp"
#include "membrane/energy.hpp"

using membrane::Energy;
using membrane::Shape;
using membrane::Term;
using membrane::Vec3;
using membrane_test::Cell;
using membrane_test::cell_center;
using membrane_test::deformed;
using membrane_test::make_cell;
using membrane_test::max_norm;

namespace {

std::vector<Vec3> term_forces(Term t, const Cell& c, const std::vector<Vec3>& x) {
  std::vector<Vec3> f(x.size());
  membrane::add_term_forces(t, c.mesh, c.el, x, f);
  return f;
}

// -dE_t/dX by central differences with step h on every coordinate.
std::vector<Vec3> finite_difference_forces(Term t, const Cell& c, std::vector<Vec3> x, double h) {
  std::vector<Vec3> f(x.size());
  for (std::size_t v = 0; v < x.size(); ++v) {
    for (double Vec3::*axis : {&Vec3::x, &Vec3::y, &Vec3::z}) {
      const double keep = x[v].*axis;
      x[v].*axis = keep + h;
      const double plus = membrane::term_energy(t, c.mesh, c.el, x);
      x[v].*axis = keep - h;
      const double minus = membrane::term_energy(t, c.mesh, c.el, x);
      x[v].*axis = keep;
      f[v].*axis = -(plus - minus) / (2 * h);
    }
  }
  return f;
}

// max |a - b| / max |b|
double relative_difference(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff = std::max(diff, membrane::norm(a[i] - b[i]));
  return diff / max_norm(b);
}

// Rotation by angle about the unit vector k (Rodrigues), about the point o, then a shift.
std::vector<Vec3> rigidly_moved(std::vector<Vec3> x, const Vec3& k, double angle, const Vec3& o,
                                const Vec3& shift) {
  for (Vec3& p : x) {
    const Vec3 r = p - o;
    const Vec3 turned =
        std::cos(angle) * r + std::sin(angle) * cross(k, r) + (1 - std::cos(angle)) * dot(k, r) * k;
    p = o + turned + shift;
  }
  return x;
}

struct Deformation {
  const char* name;
  Shape shape;
  double scale;      // about the centre
  double amplitude;  // of the random displacement, lattice units (edges are about 2 to 4 long)
};

}  // namespace

// Zero to round-off: the reference lengths, areas and angles are computed by the same formulas as
// at run time, but the compiler may contract them into fused multiply-adds differently.
TEST(Energy, ReferenceShapeHasZeroEnergyAndZeroForce) {
  for (const Shape shape : {Shape::sphere, Shape::biconcave}) {
    const Cell c = make_cell(shape, 3, true);
    std::vector<Vec3> f(c.x0.size());
    const Energy e = membrane::compute_forces(c.mesh, c.el, c.x0, f);
    const double k = c.el.moduli.stretch;  // all moduli are of this size
    const double force_scale = k / *std::min_element(c.el.length0.begin(), c.el.length0.end());
    for (const Term t : membrane::all_terms)
      EXPECT_LT(e.of(t), 1e-26 * k) << to_string(t);
    EXPECT_LT(max_norm(f), 1e-13 * force_scale);
    std::printf("%s: E = %.1e K, max |F| = %.1e K/l0\n", std::string(to_string(shape)).c_str(),
                e.total() / k, max_norm(f) / force_scale);
  }
}

TEST(Energy, BendingIsOffByDefault) {
  EXPECT_EQ(membrane::Moduli{}.bending, 0.0);
  const auto m = membrane::octahedron_sphere(2);
  const auto x0 = membrane::make_shape(m, Shape::biconcave, 22.0, cell_center);
  const auto el = membrane::make_elasticity(m, x0, membrane::Moduli{});
  const Energy e = membrane::energy(m, el, deformed(x0, 1.1, 0.3, 1));
  EXPECT_EQ(e.bending, 0.0);
  EXPECT_GT(e.stretch, 0.0);
  EXPECT_GT(e.volume, 0.0);
}

TEST(Energy, DihedralAnglesOfTheOctahedronAndASphere) {
  const auto octahedron = membrane::octahedron_sphere(0);
  const double expected = std::numbers::pi - std::acos(-1.0 / 3.0);  // 70.53 degrees
  for (double theta : membrane::dihedral_angles(octahedron, octahedron.unit_points))
    EXPECT_NEAR(theta, expected, 1e-15);
  const auto fine = membrane::octahedron_sphere(4);
  for (double theta : membrane::dihedral_angles(fine, fine.unit_points)) {
    EXPECT_GT(theta, 0.0);  // convex everywhere
    EXPECT_LT(theta, 0.1);
  }
}

TEST(Energy, SpringModuliAreUniformByDefaultOrGivenPerSpring) {
  const auto m = membrane::octahedron_sphere(1);
  const auto x0 = membrane::make_shape(m, Shape::sphere, 10.0, {});
  membrane::Moduli k;
  k.stretch = 3.0;
  const auto uniform = membrane::make_elasticity(m, x0, k);
  for (double km : uniform.spring_modulus)
    EXPECT_EQ(km, 3.0);
  std::vector<double> springs(m.edges.size(), 1.0);
  springs[0] = 1.0 + double(springs.size());  // mean 2
  const auto given = membrane::make_elasticity(m, x0, k, springs);
  EXPECT_DOUBLE_EQ(given.moduli.stretch, 2.0);
  EXPECT_EQ(given.spring_modulus, springs);
  EXPECT_THROW(membrane::make_elasticity(m, x0, k, std::vector<double>(3, 1.0)),
               std::invalid_argument);
  springs[1] = 0.0;
  EXPECT_THROW(membrane::make_elasticity(m, x0, k, springs), std::invalid_argument);
  k.volume = -1;
  EXPECT_THROW(membrane::make_elasticity(m, x0, k), std::invalid_argument);
}

class Deformed : public ::testing::TestWithParam<Deformation> {};

// Every term's analytic force against a central difference of that term (step 1e-4 on shapes
// about 22 across; truncation and round-off both stay below 1e-8 relative).
TEST_P(Deformed, EachTermsForceMatchesFiniteDifferences) {
  const Deformation d = GetParam();
  const Cell c = make_cell(d.shape, 2, true);
  const auto x = deformed(c.x0, d.scale, d.amplitude, 11);
  for (const Term t : membrane::all_terms) {
    const auto exact = term_forces(t, c, x);
    const double err = relative_difference(finite_difference_forces(t, c, x, 1e-4), exact);
    std::printf("%-12s max |F| = %.3e, relative FD error %.2e\n", std::string(to_string(t)).c_str(),
                max_norm(exact), err);
    EXPECT_GT(max_norm(exact), 0.0) << to_string(t);
    EXPECT_LT(err, 1e-6) << to_string(t);
  }
}

// compute_forces does all the terms in two fused passes: the same as the terms one by one.
TEST_P(Deformed, AllTermsTogetherEqualTheSumOfTheTerms) {
  const Deformation d = GetParam();
  const Cell c = make_cell(d.shape, 3, true);
  const auto x = deformed(c.x0, d.scale, d.amplitude, 12);
  std::vector<Vec3> together(x.size()), summed(x.size());
  const Energy e = membrane::compute_forces(c.mesh, c.el, x, together);
  for (const Term t : membrane::all_terms) {
    const double et = membrane::add_term_forces(t, c.mesh, c.el, x, summed);
    EXPECT_NEAR(e.of(t), et, 1e-14 * e.total()) << to_string(t);
    EXPECT_GT(et, 0.0) << to_string(t);
  }
  EXPECT_LT(relative_difference(together, summed), 1e-13);
}

// Net force and net torque (about the centroid) of each term vanish, to 1e-12 relative to the
// largest force (times the cell radius for the torque).
TEST_P(Deformed, NoNetForceAndNoNetTorque) {
  const Deformation d = GetParam();
  const Cell c = make_cell(d.shape, 3, true);
  const auto x = deformed(c.x0, d.scale, d.amplitude, 13);
  const Vec3 o = membrane::centroid(x);
  double radius = 0;
  for (const Vec3& p : x)
    radius = std::max(radius, membrane::norm(p - o));
  double worst_force = 0, worst_torque = 0;
  for (const Term t : membrane::all_terms) {
    const auto f = term_forces(t, c, x);
    Vec3 net, torque;
    for (std::size_t v = 0; v < x.size(); ++v) {
      net += f[v];
      torque += cross(x[v] - o, f[v]);
    }
    const double fmax = max_norm(f);
    worst_force = std::max(worst_force, membrane::norm(net) / fmax);
    worst_torque = std::max(worst_torque, membrane::norm(torque) / (fmax * radius));
    EXPECT_LT(membrane::norm(net), 1e-12 * fmax) << to_string(t);
    EXPECT_LT(membrane::norm(torque), 1e-12 * fmax * radius) << to_string(t);
  }
  std::printf("largest relative net force %.1e, net torque %.1e\n", worst_force, worst_torque);
}

// A rigid rotation and translation of a deformed shape changes no term of the energy.
TEST_P(Deformed, RigidMotionsChangeNoEnergy) {
  const Deformation d = GetParam();
  const Cell c = make_cell(d.shape, 3, true);
  const auto x = deformed(c.x0, d.scale, d.amplitude, 14);
  const Energy before = membrane::energy(c.mesh, c.el, x);
  const Vec3 k = membrane::normalized({1, -2, 0.5});
  for (const auto& [angle, shift] : {std::pair{0.0, Vec3{3.25, -1.5, 7}}, std::pair{0.7, Vec3{}},
                                     std::pair{2.9, Vec3{-5, 4, 1}}}) {
    const Energy after =
        membrane::energy(c.mesh, c.el, rigidly_moved(x, k, angle, {1, 2, 3}, shift));
    for (const Term t : membrane::all_terms)
      EXPECT_NEAR(after.of(t), before.of(t), 1e-12 * before.of(t)) << to_string(t) << " " << angle;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, Deformed,
    ::testing::Values(Deformation{"sphere_inflated", Shape::sphere, 1.05, 0.2},
                      Deformation{"biconcave_inflated", Shape::biconcave, 1.05, 0.2},
                      Deformation{"biconcave_shrunk_rough", Shape::biconcave, 0.9, 0.5}),
    [](const ::testing::TestParamInfo<Deformation>& p) { return std::string(p.param.name); });

// rbcflow bench's count of the membrane forces' work (force_work): each term's share, per edge or
// per triangle as compute_forces takes them, only where its modulus switches it on, and the
// total for the paper's cell (258 vertices, 512 triangles, 768 edges; the four terms of Eq. 2).
TEST(Energy, ForceWorkCountsTheTermsSwitchedOn) {
  const Cell c = make_cell(Shape::biconcave, 3);
  const double v = 258, t = 512, m = 768;
  ASSERT_EQ(c.mesh.vertex_count(), 258);
  ASSERT_EQ(c.mesh.triangles.size(), 512U);
  ASSERT_EQ(c.mesh.edges.size(), 768U);
  auto work = [&](membrane::Moduli k) {
    return membrane::force_work(c.mesh, membrane::make_elasticity(c.mesh, c.x0, k));
  };
  membrane::Moduli none;
  none.stretch = none.local_area = none.global_area = none.volume = none.bending = 0;
  EXPECT_EQ(work(none).flops, 0);
  EXPECT_EQ(work(none).loads, 0);
  membrane::Moduli springs = none;
  springs.stretch = 1;
  EXPECT_EQ(work(springs).flops, 27 * m);
  EXPECT_EQ(work(springs).loads, 16 * m);
  membrane::Moduli hinges = none;
  hinges.bending = 1;
  EXPECT_EQ(work(hinges).flops, 149 * m);
  EXPECT_EQ(work(hinges).loads, 29 * m);
  membrane::Moduli local = none;  // the triangles' pass alone (and its centroid)
  local.local_area = 1;
  EXPECT_EQ(work(local).flops, (134 + 9) * t + 3 * v + 3);
  EXPECT_EQ(work(local).loads, (21 + 1) * t + 3 * v);
  const membrane::Moduli paper;  // bending off
  const membrane::Work w = work(paper);
  EXPECT_EQ(w.flops, (22 + 24 + 134 + 9) * t + 2 * (3 * v + 3) + 27 * m);  // 119 058
  EXPECT_EQ(w.loads, (12 + 12 + 21 + 1) * t + 2 * 3 * v + 16 * m);         // 37 388
  // With the cell's bending on (make_cell), the hinges' work on top.
  EXPECT_EQ(membrane::force_work(c.mesh, c.el).flops, w.flops + 149 * m);
}
