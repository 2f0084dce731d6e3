// The membrane-fluid coupling of model.md §5: trilinear spreading conserves the force node by
// node, interpolation reproduces uniform and linear flows and moves the vertices by them, the
// membrane flags are the corners of the lattice cells holding a vertex, phi from the meshes holds
// the cell's volume (also across the periodic boundary), and measure reports the shape.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "coupling/coupling.hpp"
#include "fluid/grid.hpp"
#include "fluid/phase_field.hpp"
#include "fluid/two_phase.hpp"
#include "fluid/walls.hpp"
#include "membrane/mesh.hpp"
#include "membrane/shape.hpp"

using coupling::Membranes;
using membrane::Shape;
using membrane::Vec3;

namespace {

// v rounded to a multiple of 2^-20: exact in the lattice's fields in either precision (|v| < 16),
// and sums of a few such values too, so that a test of exact reproduction holds in single.
double dyadic(double v) {
  return std::round(v * 1048576.0) / 1048576.0;
}
Vec3 dyadic(const Vec3& v) {
  return {dyadic(v.x), dyadic(v.y), dyadic(v.z)};
}

coupling::Cell make_test_cell(Shape shape, double diameter, const Vec3& center, int n = 3) {
  membrane::Mesh mesh = membrane::octahedron_sphere(n);
  std::vector<Vec3> x0 = membrane::make_shape(mesh, shape, diameter, center, {1, 0, 0});
  return coupling::make_cell(std::move(mesh), std::move(x0), membrane::Moduli{});
}

// Stretched along x by `stretch` about the centroid, then every coordinate moved by a uniform
// random amount in [-amplitude, amplitude].
void deform(coupling::Cell& c, double stretch, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  const Vec3 o = membrane::centroid(c.x);
  for (Vec3& p : c.x) {
    p.x = o.x + stretch * (p.x - o.x);
    p += Vec3{u(rng), u(rng), u(rng)};
  }
}

int wrap(int j, int n) {
  return ((j % n) + n) % n;
}

// The trilinear weights of a point on the 8 corners of its lattice cell (independent of ibm::).
struct Corners {
  std::size_t node[8];
  double weight[8];
};

Corners corners(const fluid::Box& box, const Vec3& p) {
  const int i = int(std::floor(p.x)), j = int(std::floor(p.y)), k = int(std::floor(p.z));
  const double f[3] = {p.x - i, p.y - j, p.z - k};
  Corners c{};
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int e = dx + 2 * dy + 4 * dz;
        c.node[e] = box.index(wrap(i + dx, box.nx), wrap(j + dy, box.ny), wrap(k + dz, box.nz));
        c.weight[e] = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
      }
  return c;
}

// fluid.membrane's forces on the whole box (zero where no node is listed).
std::vector<Vec3> spread_on_box(const fluid::Fluid& fl) {
  std::vector<Vec3> g(fl.box.size());
  const fluid::NodeForces& m = fl.membrane;
  for (std::size_t k = 0; k < m.nodes.size(); ++k)
    g[m.nodes[k]] += Vec3{m.fx[k], m.fy[k], m.fz[k]};
  return g;
}

// Sum over the box's nodes of (phi - phi_min) / (phi_max - phi_min).
double inside_volume(const fluid::Fluid& fl) {
  const fluid::Coexistence co = fl.params.coexistence;
  double s = 0;
  for (double phi : fluid::nodes_of(fl.box, fl.now.phi))
    s += (phi - co.phi_min) / (co.phi_max - co.phi_min);
  return s;
}

fluid::FluidParams phase_params() {
  fluid::FluidParams p;
  p.coexistence = fluid::maxwell_construction(p.phase);
  return p;
}

}  // namespace

// Step 1 of model.md §5: the grid force is the vertex force times the 8 trilinear weights of its
// lattice cell, node by node, so the total force on the grid is the membrane's total force.
TEST(Coupling, SpreadingConservesTheTotalForce) {
  const fluid::Box box(24, 20, 20, fluid::Face::periodic, fluid::Face::periodic);
  fluid::Fluid fl(box, fluid::FluidParams{});
  Membranes m;
  m.cells.push_back(make_test_cell(Shape::biconcave, 10.0, {12.3, 9.7, 10.1}));
  coupling::Cell& cell = m.cells[0];
  deform(cell, 1.1, 0.3, 11);
  coupling::spread_membrane_forces(m, fl);

  Vec3 total, grid_total;
  double scale = 0, max_force = 0;
  for (const Vec3& F : cell.force) {
    total += F;
    scale += std::abs(F.x) + std::abs(F.y) + std::abs(F.z);
    max_force = std::max(max_force, membrane::norm(F));
  }
  ASSERT_GT(max_force, 1e-7);  // a deformed membrane: K ~ 2.3e-5, strains ~ 10 %
  const fluid::NodeForces& out = fl.membrane;
  ASSERT_EQ(out.fx.size(), out.nodes.size());
  EXPECT_TRUE(std::is_sorted(out.nodes.begin(), out.nodes.end()));
  EXPECT_EQ(std::adjacent_find(out.nodes.begin(), out.nodes.end()), out.nodes.end());
  for (std::size_t k = 0; k < out.nodes.size(); ++k)
    grid_total += Vec3{out.fx[k], out.fy[k], out.fz[k]};
  std::printf(
      "sum |F| = %.4e, net membrane force (%.2e, %.2e, %.2e), grid - membrane "
      "(%.2e, %.2e, %.2e)\n",
      scale, total.x, total.y, total.z, grid_total.x - total.x, grid_total.y - total.y,
      grid_total.z - total.z);
  // Eq. 3 is free of net force, so the sum of |F| is the scale of the round-off.
  EXPECT_LT(membrane::norm(total), 1e-13 * scale);
  EXPECT_NEAR(grid_total.x, total.x, 1e-15 * scale);
  EXPECT_NEAR(grid_total.y, total.y, 1e-15 * scale);
  EXPECT_NEAR(grid_total.z, total.z, 1e-15 * scale);

  // Node by node against weights computed here.
  std::vector<Vec3> expected(box.size());
  for (std::size_t j = 0; j < cell.x.size(); ++j) {
    const Corners c = corners(box, cell.x[j]);
    for (int e = 0; e < 8; ++e)
      expected[c.node[e]] += c.weight[e] * cell.force[j];
  }
  const std::vector<Vec3> got = spread_on_box(fl);
  double worst = 0;
  for (std::size_t n = 0; n < box.size(); ++n)
    worst = std::max(worst, membrane::norm(got[n] - expected[n]));
  EXPECT_LT(worst, 1e-15 * max_force);

  // One vertex alone through the coupling's stencil: its 8 weights sum to 1, so the 8 node forces
  // sum to its force.
  const std::size_t v = 17;
  const Corners c = corners(box, cell.x[v]);
  const ibm::Stencil& s = m.stencil;
  ASSERT_EQ(s.points, cell.x.size());
  ASSERT_EQ(s.point_begin[v + 1] - s.point_begin[v], 8u);  // off the lattice planes
  double weight_sum = 0;
  for (int e = 0; e < 8; ++e) {
    const std::size_t at = s.point_begin[v] + e;
    EXPECT_EQ(s.point_node[at], c.node[e]) << e;
    EXPECT_NEAR(s.point_weight[at], c.weight[e], 1e-16) << e;
    weight_sum += s.point_weight[at];
  }
  EXPECT_NEAR(weight_sum, 1.0, 2e-16);
  std::vector<double> f[3], g[3];
  for (int a = 0; a < 3; ++a) {
    f[a].assign(s.points, 0.0);
    g[a].assign(s.nodes.size(), 0.0);
  }
  f[0][v] = 0.3, f[1][v] = -1.7, f[2][v] = 2.9;
  ibm::spread(s, {{f[0].data(), f[1].data(), f[2].data()}},
              {{g[0].data(), g[1].data(), g[2].data()}});
  for (int a = 0; a < 3; ++a) {
    double sum = 0;
    int reached = 0;
    for (double x : g[a]) {
      sum += x;
      reached += x != 0.0;
    }
    EXPECT_EQ(reached, 8) << a;
    EXPECT_NEAR(sum, f[a][v], 1e-15) << a;
  }
}

// Step 2 and Eq. 25: trilinear interpolation reproduces a uniform flow at every vertex, and the
// move adds exactly the interpolated velocity; a linear flow u = a + B x is reproduced too.
TEST(Coupling, InterpolationReproducesUniformAndLinearFlows) {
  const fluid::Box box(24, 20, 20, fluid::Face::periodic, fluid::Face::periodic);
  fluid::Fluid fl(box, fluid::FluidParams{});
  Membranes m;
  m.cells.push_back(make_test_cell(Shape::biconcave, 10.0, {12.3, 9.7, 10.1}));
  deform(m.cells[0], 1.1, 0.3, 12);
  coupling::spread_membrane_forces(m, fl);

  const Vec3 a = dyadic(Vec3{0.0123, -0.0047, 0.0031});
  std::fill(fl.now.ux.begin(), fl.now.ux.end(), a.x);
  std::fill(fl.now.uy.begin(), fl.now.uy.end(), a.y);
  std::fill(fl.now.uz.begin(), fl.now.uz.end(), a.z);
  coupling::interpolate_velocity(m, fl.now);
  const std::vector<Vec3> before = m.cells[0].x;
  coupling::move_vertices(m);
  const coupling::Cell& cell = m.cells[0];
  double worst_u = 0, worst_move = 0;
  for (std::size_t j = 0; j < cell.x.size(); ++j) {
    worst_u = std::max(worst_u, membrane::norm(cell.velocity[j] - a));
    EXPECT_EQ(cell.x[j], before[j] + cell.velocity[j]) << j;  // X(t+1) = X(t) + U_j(t)
    worst_move = std::max(worst_move, membrane::norm((cell.x[j] - before[j]) - a));
  }
  std::printf("uniform flow: max |U_j - a| = %.2e, max |dX_j - a| = %.2e\n", worst_u, worst_move);
  EXPECT_LT(worst_u, 1e-15 * membrane::norm(a));
  EXPECT_LT(worst_move, 1e-15);  // the round-off of x ~ 12 plus a

  // u = a + B x on the node coordinates: the cell's stencil (x in 10..15) does not reach the wrap.
  coupling::spread_membrane_forces(m, fl);
  const double B[3][3] = {{dyadic(1.1e-3), dyadic(-0.4e-3), dyadic(0.7e-3)},
                          {dyadic(0.2e-3), dyadic(0.9e-3), dyadic(-1.3e-3)},
                          {dyadic(-0.6e-3), dyadic(0.5e-3), dyadic(0.8e-3)}};
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x) {
        const std::size_t n = box.index(x, y, z);
        fl.now.ux[n] = a.x + B[0][0] * x + B[0][1] * y + B[0][2] * z;
        fl.now.uy[n] = a.y + B[1][0] * x + B[1][1] * y + B[1][2] * z;
        fl.now.uz[n] = a.z + B[2][0] * x + B[2][1] * y + B[2][2] * z;
      }
  coupling::interpolate_velocity(m, fl.now);
  double worst_linear = 0;
  for (std::size_t j = 0; j < cell.x.size(); ++j) {
    const Vec3& p = cell.x[j];
    const Vec3 u{a.x + B[0][0] * p.x + B[0][1] * p.y + B[0][2] * p.z,
                 a.y + B[1][0] * p.x + B[1][1] * p.y + B[1][2] * p.z,
                 a.z + B[2][0] * p.x + B[2][1] * p.y + B[2][2] * p.z};
    worst_linear = std::max(worst_linear, membrane::norm(cell.velocity[j] - u));
  }
  std::printf("linear flow: max |U_j - u(X_j)| = %.2e\n", worst_linear);
  EXPECT_LT(worst_linear, 1e-16);  // |u| ~ 0.03
}

// Step 1's flags: the sorted, unique corners of the lattice cells holding a vertex (also across
// the periodic x boundary), with the membrane's viscosity, which fluid::step puts in place of the
// viscosity from phi at exactly those nodes.
TEST(Coupling, MembraneFlagsAreTheCornersOfTheCellsHoldingAVertex) {
  const fluid::Box box(24, 20, 20, fluid::Face::periodic, fluid::Face::periodic);
  fluid::FluidParams p;
  fluid::Fluid fl(box, p);
  Membranes m;
  m.viscosity = 0.05;  // neither mu_outer nor mu_inner
  m.cells.push_back(make_test_cell(Shape::biconcave, 10.0, {12.3, 9.7, 10.1}));
  m.cells.push_back(make_test_cell(Shape::sphere, 6.0, {0.6, 10.2, 9.4}));  // x from -2.4 to 3.6
  deform(m.cells[0], 1.1, 0.3, 13);
  coupling::spread_membrane_forces(m, fl);

  std::vector<std::size_t> expected;
  for (const coupling::Cell& c : m.cells)
    for (const Vec3& x : c.x) {
      const Corners k = corners(box, x);
      expected.insert(expected.end(), k.node, k.node + 8);
    }
  std::sort(expected.begin(), expected.end());
  expected.erase(std::unique(expected.begin(), expected.end()), expected.end());
  std::printf("%zu vertices flag %zu nodes, %zu nodes take a force\n",
              m.cells[0].x.size() + m.cells[1].x.size(), expected.size(), fl.membrane.nodes.size());
  EXPECT_EQ(fl.membrane.flagged, expected);
  EXPECT_TRUE(std::includes(expected.begin(), expected.end(), fl.membrane.nodes.begin(),
                            fl.membrane.nodes.end()));
  const auto wrapped = std::count_if(expected.begin(), expected.end(),
                                     [&](std::size_t n) { return box.coordinates(n)[0] >= 20; });
  EXPECT_GT(wrapped, 0);  // the sphere's corners at x = -3..-1 are nodes 21..23
  EXPECT_EQ(fl.membrane.viscosity, m.viscosity);

  fluid::step(fl);
  for (std::size_t n : expected)
    ASSERT_EQ(fl.d.mu[n], fluid::real(m.viscosity)) << n;
  std::size_t others = 0;
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x)
        if (const std::size_t n = box.index(x, y, z);
            !std::binary_search(expected.begin(), expected.end(), n)) {
          ASSERT_EQ(fl.d.mu[n], fluid::real(p.mu_outer))
              << n;  // phi = phi_min everywhere before the step
          ++others;
        }
  EXPECT_EQ(others + expected.size(), box.nodes());
}

// A periodic box of 24 x 20 x 20 with one biconcave cell (D0 = 10 at (12.3, 9.7, 10.1)), its
// forces spread once.
struct OneCell {
  fluid::Box box{24, 20, 20, fluid::Face::periodic, fluid::Face::periodic};
  fluid::Fluid fl{box, fluid::FluidParams{}};
  Membranes m;
  OneCell() {
    m.cells.push_back(make_test_cell(Shape::biconcave, 10.0, {12.3, 9.7, 10.1}));
    coupling::spread_membrane_forces(m, fl);
  }
};

// Vertices that stay in their lattice cells: the next step updates the stencil's weights, and
// the stencil and the flags are those the vertices give (the flags the fluid sees too, in a new
// fluid); a vertex that leaves its cell makes the step build them again.
TEST(Coupling, StencilIsBuiltAgainOnlyWhereAVertexLeavesItsCell) {
  OneCell c;
  const fluid::Box& box = c.box;
  fluid::Fluid& fl = c.fl;
  Membranes& m = c.m;
  EXPECT_EQ(m.stencil_builds, 1);
  auto expect_as_built = [&](const fluid::Fluid& f) {
    ibm::Stencil fresh;
    std::vector<double> xyz[3];
    for (const Vec3& v : m.cells[0].x) {
      xyz[0].push_back(v.x);
      xyz[1].push_back(v.y);
      xyz[2].push_back(v.z);
    }
    ibm::build_stencil(fluid::ibm_grid(box), xyz[0], xyz[1], xyz[2], ibm::Kernel::trilinear, fresh);
    EXPECT_EQ(m.stencil.point_weight, fresh.point_weight);
    EXPECT_EQ(m.stencil.node_weight, fresh.node_weight);
    EXPECT_EQ(f.membrane.nodes, fresh.nodes);
    std::vector<std::size_t> flagged;
    coupling::flagged_nodes(m, box, flagged);
    EXPECT_EQ(f.membrane.flagged, flagged);
  };
  for (Vec3& v : m.cells[0].x) {  // 1e-3 along x: in its cell still (none within 1e-3 of a face)
    ASSERT_NE(std::floor(v.x + 1e-3), std::floor(v.x) + 1.0);
    v.x += 1e-3;
  }
  fluid::Fluid other(box, fluid::FluidParams{});
  coupling::spread_membrane_forces(m, other);
  EXPECT_EQ(m.stencil_builds, 1);  // updated
  expect_as_built(other);
  m.cells[0].x[5].x = std::floor(m.cells[0].x[5].x) + 1.25;  // into the next cell
  coupling::spread_membrane_forces(m, fl);
  EXPECT_EQ(m.stencil_builds, 2);
  expect_as_built(fl);
}

// A step's parts are each timed (rbcflow bench's cell parts), and cell_work counts them from the
// stencil the step built: every vertex of the cell reaches the 8 corners of its lattice cell, the
// forces' work is the mesh's (membrane::force_work) and the rest goes by entries and vertices.
TEST(Coupling, EachPartOfTheCellsStepIsTimedAndCounted) {
  OneCell c;
  Membranes& m = c.m;
  coupling::interpolate_velocity(m, c.fl.now, c.fl.d, {0, 0, 0}, 0.5);
  coupling::move_vertices(m);
  const Membranes::Times& t = m.last_times;
  for (const double s : {t.forces, t.stencil, t.spread, t.interpolation, t.move})
    EXPECT_GT(s, 0);
  const double v = double(m.cells[0].x.size()), e = double(m.stencil.point_node.size()),
               n = double(m.stencil.nodes.size());
  ASSERT_EQ(e, 8 * v);
  ASSERT_GT(n, v);
  const coupling::CellWork w = coupling::cell_work(m);
  const membrane::Work forces = membrane::force_work(m.cells[0].mesh, m.cells[0].elasticity);
  EXPECT_EQ(w.forces.flops, forces.flops);
  EXPECT_EQ(w.forces.loads, forces.loads + 3 * v);
  // The counts as the code reads (cell_work's comments): per vertex and per entry.
  EXPECT_EQ(w.stencil.flops, 31 * v);
  EXPECT_EQ(w.stencil.loads, 7 * v + 4 * e);
  EXPECT_EQ(w.spread.flops, 6 * e + 3 * n);
  EXPECT_EQ(w.spread.loads, 5 * e + 3 * n + double(m.flagged.size()));
  EXPECT_EQ(w.interpolation.flops, 12 * e + 9 * v);  // u and V + F (alpha 1/2)
  EXPECT_EQ(w.interpolation.loads, 12 * e + 17 * v);
  EXPECT_EQ(w.move.flops, 3 * v);
  EXPECT_EQ(w.move.loads, 6 * v);
  m.velocity_alpha = 0;  // u alone
  EXPECT_EQ(coupling::cell_work(m).interpolation.flops, 6 * e);
  EXPECT_EQ(coupling::cell_work(m).interpolation.loads, 6 * e + 7 * v);
  m.velocity_alpha = 0.5;
  // Two cells (the second 8 lower in z, sharing some of the first's nodes): the parts counted
  // by vertex and entry, each twice.
  m.cells.push_back(make_test_cell(Shape::biconcave, 10.0, {12.3, 9.7, 2.1}));
  coupling::spread_membrane_forces(m, c.fl);
  const coupling::CellWork two = coupling::cell_work(m);
  EXPECT_EQ(two.forces.flops, 2 * w.forces.flops);
  EXPECT_EQ(two.interpolation.flops, 2 * w.interpolation.flops);
  EXPECT_EQ(two.move.flops, 2 * w.move.flops);
}

// phi from the meshes: the inside fraction of each node's unit cube sums to the mesh volume,
// nodes whose cube the surface misses are phi_max (inside) or phi_min (outside) exactly.
TEST(Coupling, InitialPhaseHoldsTheCellVolume) {
  const fluid::Box box(24, 24, 24, fluid::Face::periodic, fluid::Face::periodic);
  const fluid::FluidParams p = phase_params();
  const fluid::Coexistence co = p.coexistence;
  for (auto [shape, diameter] : {std::pair{Shape::sphere, 12.0}, {Shape::biconcave, 16.0}}) {
    fluid::Fluid fl(box, p);
    Membranes m;
    const Vec3 center{12.3, 11.7, 12.1};
    m.cells.push_back(make_test_cell(shape, diameter, center));
    const coupling::Cell& c = m.cells[0];
    coupling::initialise_phase(m, fl);
    const double v = membrane::volume(c.mesh, c.x), sum = inside_volume(fl);
    std::printf("%s D = %.0f: sum of phi fractions %.4f, mesh volume %.4f, error %+.4f %%\n",
                std::string(membrane::to_string(shape)).c_str(), diameter, sum, v,
                100 * (sum / v - 1));
    EXPECT_NEAR(sum / v, 1.0, 0.005);

    // A node's cube (half-diagonal sqrt(3)/2) misses the surface if every vertex is farther than
    // that plus the largest circumradius of a triangle.
    double reach = 0;
    for (const membrane::Triangle& t : c.mesh.triangles) {
      const Vec3 &a = c.x[t[0]], &b = c.x[t[1]], &d = c.x[t[2]];
      const double la = membrane::norm(b - d), lb = membrane::norm(d - a),
                   lc = membrane::norm(a - b);
      const double two_area = membrane::norm(membrane::cross(b - a, d - a));
      reach = std::max(reach, la * lb * lc / (2 * two_area));
    }
    reach += std::sqrt(3.0) / 2;
    int inside = 0, outside = 0, between = 0;
    for (int z = 0; z < box.nz; ++z)
      for (int y = 0; y < box.ny; ++y)
        for (int x = 0; x < box.nx; ++x) {
          const Vec3 node{double(x), double(y), double(z)};
          const std::size_t n = box.index(x, y, z);
          double nearest = 1e300;
          for (const Vec3& q : c.x)
            nearest = std::min(nearest, membrane::norm(q - node));
          const double phi = fl.now.phi[n];
          if (nearest > reach) {
            // Every vertex lies within D / 2 of the centre, so the cell does too.
            if (membrane::norm(node - center) < 0.5 * diameter &&
                membrane::winding_number(c.mesh, c.x, node) > 0.5) {
              ASSERT_EQ(phi, double(fluid::real(co.phi_max))) << x << " " << y << " " << z;
              ++inside;
            } else {
              ASSERT_EQ(phi, double(fluid::real(co.phi_min))) << x << " " << y << " " << z;
              ++outside;
            }
          } else {
            EXPECT_GE(phi, double(fluid::real(co.phi_min)));
            EXPECT_LE(phi, double(fluid::real(co.phi_max)));
            ++between;
          }
        }
    std::printf("  %d nodes far inside, %d far outside, %d near the surface (reach %.2f)\n", inside,
                outside, between, reach);
    EXPECT_GT(inside, 0);
  }
}

// The lattice sees x modulo nx: a cell across the periodic x boundary gets phi shifted by the
// whole number of nodes it was moved by, and the same total.
TEST(Coupling, InitialPhaseAcrossThePeriodicXBoundary) {
  const fluid::Box box(24, 20, 20, fluid::Face::periodic, fluid::Face::periodic);
  const fluid::FluidParams p = phase_params();
  for (auto [shape, diameter] : {std::pair{Shape::sphere, 12.0}, {Shape::biconcave, 16.0}}) {
    fluid::Fluid across(box, p), middle(box, p);
    Membranes a, b;
    a.cells.push_back(make_test_cell(shape, diameter, {1.0, 9.7, 10.1}));
    b.cells.push_back(make_test_cell(shape, diameter, {13.0, 9.7, 10.1}));
    coupling::initialise_phase(a, across);
    coupling::initialise_phase(b, middle);
    const double sa = inside_volume(across), sb = inside_volume(middle);
    std::printf("%s: across %.10f, middle %.10f, relative difference %.1e\n",
                std::string(membrane::to_string(shape)).c_str(), sa, sb, std::abs(sa / sb - 1));
    EXPECT_NEAR(sa / sb, 1.0, 1e-9);
    double worst = 0;
    for (int z = 0; z < box.nz; ++z)
      for (int y = 0; y < box.ny; ++y)
        for (int x = 0; x < box.nx; ++x)
          worst = std::max(worst, std::abs(double(across.now.phi[box.index(x, y, z)]) -
                                           middle.now.phi[box.index((x + 12) % 24, y, z)]));
    EXPECT_LT(worst, 1e-9);
  }
}

// fluid::ibm_grid makes y and z periodic as the box is, and the stencil and flags wrap there; phi
// from the meshes should wrap the same way for a cell across a periodic y (or z) boundary.
TEST(Coupling, InitialPhaseAcrossThePeriodicYBoundary) {
  const fluid::Box box(24, 20, 20, fluid::Face::periodic, fluid::Face::periodic);
  const fluid::FluidParams p = phase_params();
  fluid::Fluid across(box, p), middle(box, p);
  Membranes a, b;
  a.cells.push_back(make_test_cell(Shape::sphere, 12.0, {12.3, 1.0, 10.1}));
  b.cells.push_back(make_test_cell(Shape::sphere, 12.0, {12.3, 11.0, 10.1}));
  coupling::initialise_phase(a, across);
  coupling::initialise_phase(b, middle);
  const double sa = inside_volume(across), sb = inside_volume(middle);
  std::printf("sphere across y = 0: %.4f, in the middle: %.4f\n", sa, sb);
  EXPECT_NEAR(sa / sb, 1.0, 1e-9);
}

// What model.md §6 reports: the undeformed biconcave disk facing x has Gamma = max thickness /
// D0, area and volume ratios 1; a stretch along x scales Gamma and the volume by it; the
// velocity is the mean vertex velocity.
TEST(Coupling, MeasureReportsShapeAndVelocity) {
  const double d0 = 16.0;
  const Vec3 center{12.3, 11.7, 12.1};
  coupling::Cell c = make_test_cell(Shape::biconcave, d0, center);
  coupling::CellState s = coupling::measure(c);
  std::printf("Gamma = %.5f (max thickness / D0 = %.4f), extent (%.4f, %.4f, %.4f)\n", s.gamma,
              membrane::biconcave_max_thickness, s.extent.x, s.extent.y, s.extent.z);
  EXPECT_NEAR(s.gamma / membrane::biconcave_max_thickness, 1.0, 0.03);
  EXPECT_NEAR(s.extent.y, d0, 1e-12);
  EXPECT_NEAR(s.extent.z, d0, 1e-12);
  EXPECT_NEAR(s.area, 1.0, 1e-15);
  EXPECT_NEAR(s.volume, 1.0, 1e-15);
  EXPECT_NEAR(membrane::norm(s.centroid - center), 0.0, 1e-13);
  EXPECT_EQ(s.velocity, Vec3{});

  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.01, 0.01);
  Vec3 mean;
  for (Vec3& v : c.velocity) {
    v = {0.004 + u(rng), u(rng), u(rng)};
    mean += v;
  }
  mean = mean / double(c.velocity.size());
  const double gamma0 = s.gamma;
  for (Vec3& x : c.x)
    x.x = center.x + 1.1 * (x.x - center.x);
  s = coupling::measure(c);
  EXPECT_NEAR(membrane::norm(s.velocity - mean), 0.0, 1e-17);
  EXPECT_NEAR(s.gamma, 1.1 * gamma0, 1e-12);
  EXPECT_NEAR(s.volume, 1.1, 1e-12);
  EXPECT_GT(s.area, 1.0);
}

// Along a wall axis the corners do not wrap: a vertex on the last node plane (y = ny - 1, its
// upper corners' weights zero, so the stencil is valid) flags no node on the opposite wall y = 0.
TEST(Coupling, MembraneFlagsDoNotWrapAcrossAWall) {
  const fluid::Box box(24, 20, 20, fluid::Face::wall, fluid::Face::wall);
  fluid::Fluid fl(box, fluid::FluidParams{});
  Membranes m;
  m.cells.push_back(make_test_cell(Shape::sphere, 10.0, {12.3, 14.0, 10.1}));  // top at y = 19
  double top = 0;
  for (const Vec3& x : m.cells[0].x)
    top = std::max(top, x.y);
  ASSERT_EQ(top, 19.0);
  coupling::spread_membrane_forces(m, fl);
  int at_y0 = 0;
  for (std::size_t n : fl.membrane.flagged)
    at_y0 += box.coordinates(n)[1] == 0;
  EXPECT_EQ(at_y0, 0);
}

// The time-centred vertex velocity of the run: U_j = u + alpha (V + F + body force) interpolated,
// here with uniform fields, so U_j is exactly that sum; alpha = 0 is U_j = u (Eq. 25).
TEST(Coupling, TimeCentredVelocityAddsHalfTheCollisionsMomentum) {
  OneCell c;
  fluid::Fluid& fl = c.fl;
  Membranes& m = c.m;
  const Vec3 a = dyadic(Vec3{0.0123, -0.0047, 0.0031}), v = dyadic(Vec3{2e-4, -3e-4, 5e-5});
  const std::array<double, 3> body = {1e-5, 0.0, -2e-5};
  std::fill(fl.now.ux.begin(), fl.now.ux.end(), a.x);
  std::fill(fl.now.uy.begin(), fl.now.uy.end(), a.y);
  std::fill(fl.now.uz.begin(), fl.now.uz.end(), a.z);
  std::fill(fl.d.vx.begin(), fl.d.vx.end(), v.x);
  std::fill(fl.d.vy.begin(), fl.d.vy.end(), v.y);
  std::fill(fl.d.vz.begin(), fl.d.vz.end(), v.z);
  for (double alpha : {0.0, 0.5, 1.0}) {
    coupling::interpolate_velocity(m, fl.now, fl.d, body, alpha);
    const Vec3 expected = a + alpha * (v + Vec3{body[0], body[1], body[2]});
    double worst = 0;
    for (const Vec3& u : m.cells[0].velocity)
      worst = std::max(worst, membrane::norm(u - expected));
    EXPECT_LT(worst, 1e-17) << "alpha " << alpha;
  }
}

// coupling.volume_correction: a velocity that inflates the cell (a uniform expansion plus a
// random part) is corrected so that the move returns the cell to its reference volume; the
// centroid's velocity is unchanged, and a velocity that keeps the volume (a translation) is left
// as it is. Without the correction the same move changes the volume by 14 %.
TEST(Coupling, VolumeCorrectionReturnsTheCellToItsReferenceVolume) {
  Membranes m;
  m.cells.push_back(make_test_cell(Shape::biconcave, 16.0, {20.0, 11.0, 12.0}));
  m.conserve_volume = true;
  coupling::Cell& c = m.cells[0];
  deform(c, 1.1, 0.2, 7);  // a deformed cell, away from its reference volume
  const Vec3 mid = membrane::centroid(c.x);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> r(-0.02, 0.02);
  c.velocity.resize(c.x.size());
  Vec3 mean;
  for (std::size_t j = 0; j < c.x.size(); ++j) {
    c.velocity[j] = 0.01 * (c.x[j] - mid) + Vec3{0.05 + r(rng), r(rng), r(rng)};
    mean += c.velocity[j] / double(c.x.size());
  }
  std::vector<Vec3> uncorrected = c.x;
  for (std::size_t j = 0; j < c.x.size(); ++j)
    uncorrected[j] += c.velocity[j];
  const double v0 = c.elasticity.volume0;
  const double before = membrane::volume(c.mesh, uncorrected) / v0 - 1;
  const double largest = coupling::conserve_volume(m);
  Vec3 corrected_mean;
  for (const Vec3& v : c.velocity)
    corrected_mean += v / double(c.x.size());
  coupling::move_vertices(m);
  const double after = membrane::volume(c.mesh, c.x) / v0 - 1;
  std::printf("volume after the move: %+.3e uncorrected, %+.3e corrected (largest change %.3e)\n",
              before, after, largest);
  EXPECT_GT(std::abs(before), 0.02);
  EXPECT_LT(std::abs(after), 1e-12);
  EXPECT_GT(largest, 0.01);
  EXPECT_LT(largest, 0.5);
  EXPECT_LT(membrane::norm(corrected_mean - mean), 1e-15);

  // At the reference volume, a translation is left alone.
  for (Vec3& v : c.velocity)
    v = {0.03, -0.01, 0.02};
  EXPECT_LT(coupling::conserve_volume(m), 1e-14);
  for (const Vec3& v : c.velocity)
    EXPECT_LT(membrane::norm(v - Vec3{0.03, -0.01, 0.02}), 1e-14);
}

// A vertex beyond a wall face: spread_membrane_forces builds the stencil on one thread while
// another flags the nodes, and the stencil's error still reaches the caller as an exception.
// Which thread takes which section is the runtime's choice (libgomp gives the stencil to the
// second thread in 10-30 % of calls), so the 2-thread call is made 50 times.
TEST(Coupling, AVertexBeyondAWallFaceIsAnErrorOnAnyThread) {
  const fluid::Box box(24, 20, 20, fluid::Face::wall, fluid::Face::wall);
  fluid::Fluid fl(box, fluid::FluidParams{});
  Membranes m;
  m.cells.push_back(make_test_cell(Shape::biconcave, 10.0, {12.0, 10.0, 10.0}));
  for (Vec3& x : m.cells[0].x)
    x.y += 6.0;  // past y = 19
  const int threads = omp_get_max_threads();
  for (int t : {1, 2}) {
    omp_set_num_threads(t);
    for (int call = 0; call < (t == 1 ? 1 : 50); ++call)
      EXPECT_THROW(coupling::spread_membrane_forces(m, fl), std::invalid_argument) << t;
  }
  omp_set_num_threads(threads);
}
