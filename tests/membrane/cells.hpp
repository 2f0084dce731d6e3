#pragma once
// Test cells: a shape on a mesh with its reference state, and deformations of it.
#include <random>
#include <vector>

#include "membrane/energy.hpp"
#include "membrane/mesh.hpp"
#include "membrane/shape.hpp"

namespace membrane_test {

using membrane::Vec3;

// A cell far from the origin, as in a real box (the paper's D0 = 22 case, cell at x = 10.5).
inline const Vec3 cell_center{10.5, 28.0, 28.0};
inline constexpr double cell_diameter = 22.0;

struct Cell {
  membrane::Mesh mesh;
  std::vector<Vec3> x0;
  membrane::Elasticity el;
};

// A cell with every term switched on; random_springs draws each K^l_m from [0.5, 1.5] K^l.
inline Cell make_cell(membrane::Shape shape, int subdivisions, bool random_springs = false,
                      const Vec3& axis = {1, 0, 0}) {
  Cell c;
  c.mesh = membrane::octahedron_sphere(subdivisions);
  c.x0 = membrane::make_shape(c.mesh, shape, cell_diameter, cell_center, axis);
  membrane::Moduli k;
  k.bending = 0.5 * k.stretch;  // off by default; on here so that every term is tested
  std::vector<double> springs;
  if (random_springs) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> factor(0.5, 1.5);
    for (std::size_t m = 0; m < c.mesh.edges.size(); ++m)
      springs.push_back(k.stretch * factor(rng));
  }
  c.el = membrane::make_elasticity(c.mesh, c.x0, k, springs);
  return c;
}

// x scaled by `scale` about the cell centre, then every coordinate moved by a uniform random
// amount in [-amplitude, amplitude].
inline std::vector<Vec3> deformed(std::vector<Vec3> x, double scale, double amplitude,
                                  unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  for (Vec3& p : x)
    p = cell_center + scale * (p - cell_center) + Vec3{u(rng), u(rng), u(rng)};
  return x;
}

inline double max_norm(const std::vector<Vec3>& v) {
  double m = 0;
  for (const Vec3& p : v)
    m = std::max(m, membrane::norm(p));
  return m;
}

}  // namespace membrane_test
