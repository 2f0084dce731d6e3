// Shapes and what they measure: the sphere's volume and area converge at second order, the
// biconcave (Evans-Fung) disk meets its quadrature values, its thin axis turns to any direction.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "cells.hpp"
#include "membrane/mesh.hpp"
#include "membrane/shape.hpp"

using membrane::Shape;
using membrane::Vec3;
using membrane_test::cell_center;
using membrane_test::cell_diameter;

namespace {

constexpr double pi = std::numbers::pi;

struct Measures {
  double volume, area;
};

Measures measure(Shape shape, int n, double diameter, const Vec3& axis = {1, 0, 0}) {
  const membrane::Mesh m = membrane::octahedron_sphere(n);
  const auto x = membrane::make_shape(m, shape, diameter, cell_center, axis);
  return {membrane::volume(m, x), membrane::area(m, x)};
}

}  // namespace

// The inscribed mesh under-estimates both; the error falls by 4 per subdivision (second order in
// the edge length h ~ 2^-n).
TEST(Sphere, VolumeAndAreaConvergeAtSecondOrder) {
  const double r = 0.5 * cell_diameter;
  const double v_exact = 4.0 / 3.0 * pi * r * r * r, a_exact = 4 * pi * r * r;
  double last_v = 0, last_a = 0;
  for (int n = 0; n <= membrane::max_subdivisions; ++n) {
    const Measures s = measure(Shape::sphere, n, cell_diameter);
    const double ev = 1 - s.volume / v_exact, ea = 1 - s.area / a_exact;
    EXPECT_GT(ev, 0);
    EXPECT_GT(ea, 0);
    if (n > 0) {
      const double rate_v = std::log2(last_v / ev), rate_a = std::log2(last_a / ea);
      std::printf("n = %d: volume error %.3e (order %.3f), area error %.3e (order %.3f)\n", n, ev,
                  rate_v, ea, rate_a);
      const double tol = n >= 5 ? 0.01 : n >= 3 ? 0.1 : 1.0;  // the asymptotic range from n = 3
      EXPECT_NEAR(rate_v, 2.0, tol) << n;
      EXPECT_NEAR(rate_a, 2.0, tol) << n;
    }
    last_v = ev;
    last_a = ea;
  }
  EXPECT_LT(last_v, 4e-4);  // n = 6: 3.7e-4 and 2.1e-4
  EXPECT_LT(last_a, 2.5e-4);
}

// The reference values themselves, by quadrature of the Evans-Fung profile (a surface of
// revolution: frustums between 20000 points of the meridian).
TEST(Biconcave, ReferenceValuesMatchQuadrature) {
  const int segments = 20000;
  double v = 0, a = 0, max_thickness = 0;
  Vec3 last = membrane::evans_fung({0, 0, 1}, 1.0);
  for (int i = 1; i <= segments; ++i) {
    const double t = pi * i / segments;
    const Vec3 p = membrane::evans_fung({std::sin(t), 0, std::cos(t)}, 1.0);
    v += pi * (last.x * last.x + last.x * p.x + p.x * p.x) / 3 * (last.z - p.z);
    a += pi * (last.x + p.x) * std::hypot(p.x - last.x, p.z - last.z);
    max_thickness = std::max(max_thickness, 2 * p.z);
    last = p;
  }
  EXPECT_NEAR(v, membrane::biconcave_volume_ratio, 1e-5);
  EXPECT_NEAR(a, membrane::biconcave_area_ratio, 1e-5);
  EXPECT_NEAR(membrane::reduced_volume(v, a), membrane::biconcave_reduced_volume, 1e-4);
  EXPECT_NEAR(max_thickness, membrane::biconcave_max_thickness, 1e-4);
  EXPECT_NEAR(2 * membrane::evans_fung({0, 0, 1}, 1.0).z, membrane::biconcave_centre_thickness,
              1e-15);
}

struct BiconcaveCase {
  int subdivisions;
  double tolerance;  // relative, on V/D0^3 and A/D0^2
};

class BiconcaveMesh : public ::testing::TestWithParam<BiconcaveCase> {};

TEST_P(BiconcaveMesh, VolumeAreaAndReducedVolumeNearTheExactDisk) {
  const auto [n, tol] = GetParam();
  const Measures s = measure(Shape::biconcave, n, cell_diameter);
  const double d3 = std::pow(cell_diameter, 3), d2 = cell_diameter * cell_diameter;
  const double v = s.volume / d3, a = s.area / d2, rv = membrane::reduced_volume(s.volume, s.area);
  std::printf("n = %d: V/D0^3 = %.5f (%+.3f %%), A/D0^2 = %.5f (%+.3f %%), reduced volume %.4f\n",
              n, v, 100 * (v / membrane::biconcave_volume_ratio - 1), a,
              100 * (a / membrane::biconcave_area_ratio - 1), rv);
  EXPECT_NEAR(v / membrane::biconcave_volume_ratio, 1.0, tol);
  EXPECT_NEAR(a / membrane::biconcave_area_ratio, 1.0, tol);
  EXPECT_NEAR(rv, 0.644, 0.005);
}

INSTANTIATE_TEST_SUITE_P(Subdivisions, BiconcaveMesh,
                         ::testing::Values(BiconcaveCase{3, 0.03}, BiconcaveCase{5, 0.005}),
                         [](const ::testing::TestParamInfo<BiconcaveCase>& p) {
                           return std::string("n").append(std::to_string(p.param.subdivisions));
                         });

// Turned to any axis: the centre thickness 0.1035 D0 lies along the axis, the rim (diameter D0)
// across it, and volume and area do not change.
TEST(Biconcave, ThinAxisTurnsToAnyDirection) {
  const membrane::Mesh m = membrane::octahedron_sphere(4);
  const Measures along_z = measure(Shape::biconcave, 4, cell_diameter, {0, 0, 1});
  for (const Vec3 axis :
       {Vec3{1, 0, 0}, Vec3{0, 0, 1}, Vec3{0, 0, -1}, Vec3{0.3, -0.5, 0.8}, Vec3{-2, 1e-3, 0}}) {
    const Vec3 a = membrane::normalized(axis);
    EXPECT_NEAR(membrane::norm(membrane::rotate_z_to(axis, {0, 0, 1}) - a), 0, 1e-15);
    const auto x = membrane::make_shape(m, Shape::biconcave, cell_diameter, cell_center, axis);
    double centre_thickness = 0, along = 0, across = 0;
    for (const Vec3& p : x) {
      const Vec3 r = p - cell_center;
      const double h = dot(r, a), w = membrane::norm(r - h * a);
      if (w < 1e-9) centre_thickness += std::abs(h);  // the two vertices on the axis
      along = std::max(along, std::abs(h));
      across = std::max(across, w);
    }
    EXPECT_NEAR(centre_thickness / cell_diameter, membrane::biconcave_centre_thickness, 1e-14);
    EXPECT_NEAR(across, 0.5 * cell_diameter, 1e-12);
    EXPECT_NEAR(2 * along / cell_diameter, membrane::biconcave_max_thickness, 0.003);
    EXPECT_NEAR(membrane::volume(m, x), along_z.volume, 1e-10 * along_z.volume);
    EXPECT_NEAR(membrane::area(m, x), along_z.area, 1e-10 * along_z.area);
  }
}

TEST(Shape, NamesAndBadArguments) {
  EXPECT_EQ(membrane::parse_shape("sphere"), Shape::sphere);
  EXPECT_EQ(membrane::parse_shape("biconcave"), Shape::biconcave);
  EXPECT_FALSE(membrane::parse_shape("disk"));
  EXPECT_EQ(membrane::to_string(Shape::biconcave), "biconcave");
  const membrane::Mesh m = membrane::octahedron_sphere(1);
  EXPECT_THROW(membrane::make_shape(m, Shape::sphere, 0.0, {}), std::invalid_argument);
  EXPECT_THROW(membrane::make_shape(m, Shape::sphere, NAN, {}), std::invalid_argument);
  EXPECT_THROW(membrane::make_shape(m, Shape::biconcave, 1.0, {}, {0, 0, 0}),
               std::invalid_argument);
}

TEST(Shape, ReducedVolumeOfASphereIsOne) {
  EXPECT_NEAR(membrane::reduced_volume(4.0 / 3.0 * pi, 4 * pi), 1.0, 1e-15);
}

TEST(Shape, VertexNormalsPointOutward) {
  const membrane::Mesh m = membrane::octahedron_sphere(3);
  const auto x = membrane::make_shape(m, Shape::biconcave, cell_diameter, cell_center);
  const auto n = membrane::vertex_normals(m, x);
  for (int v = 0; v < m.vertex_count(); ++v) {
    EXPECT_NEAR(membrane::norm(n[v]), 1.0, 1e-14);
    // On the unit sphere the normal is the point itself; the mapping keeps the outward side.
    EXPECT_GT(dot(n[v], membrane::rotate_z_to({1, 0, 0}, m.unit_points[v])), 0) << v;
  }
}

// dV/dX against central differences of V, on a deformed biconcave cell; the gradients sum to zero.
TEST(Shape, VolumeGradientMatchesFiniteDifferences) {
  const membrane::Mesh m = membrane::octahedron_sphere(2);
  std::vector<membrane::Vec3> x =
      membrane::make_shape(m, membrane::Shape::biconcave, 10.0, {3.0, -2.0, 5.0}, {1, 1, 0});
  for (std::size_t j = 0; j < x.size(); ++j)
    x[j].z += 0.3 * std::sin(double(j));
  std::vector<membrane::Vec3> g(x.size());
  membrane::volume_gradient(m, x, g);
  membrane::Vec3 sum;
  double worst = 0, scale = 0;
  const double h = 1e-5;
  for (std::size_t j = 0; j < x.size(); ++j) {
    sum += g[j];
    for (int a = 0; a < 3; ++a) {
      std::vector<membrane::Vec3> p = x, q = x;
      double* pa = a == 0 ? &p[j].x : a == 1 ? &p[j].y : &p[j].z;
      double* qa = a == 0 ? &q[j].x : a == 1 ? &q[j].y : &q[j].z;
      *pa += h;
      *qa -= h;
      const double fd = (membrane::volume(m, p) - membrane::volume(m, q)) / (2 * h);
      const double ga = a == 0 ? g[j].x : a == 1 ? g[j].y : g[j].z;
      worst = std::max(worst, std::abs(fd - ga));
      scale = std::max(scale, std::abs(ga));
    }
  }
  EXPECT_LT(worst, 1e-7 * scale);
  EXPECT_LT(membrane::norm(sum), 1e-12 * scale);
}
