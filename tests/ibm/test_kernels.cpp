// Immersed-boundary kernels, interpolation and spreading (Eqs. 17-19, 21).
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "ibm/kernels.hpp"

using namespace ibm;

TEST(Peskin4, PartitionOfUnityFirstMomentAndSquareSum) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> offset(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double a = offset(rng);
    double sum = 0, first = 0, square = 0;
    for (int j = -3; j <= 3; ++j) {
      const double r = j - a, w = peskin4(r);
      sum += w;
      first += r * w;
      square += w * w;
    }
    EXPECT_NEAR(sum, 1.0, 1e-14);
    EXPECT_NEAR(first, 0.0, 1e-14);
    EXPECT_NEAR(square, 3.0 / 8.0, 1e-14);
  }
  EXPECT_DOUBLE_EQ(peskin4(0.0), 0.5);
  EXPECT_DOUBLE_EQ(peskin4(2.0), 0.0);
  EXPECT_NEAR(peskin4(1.0 - 1e-12), peskin4(1.0 + 1e-12), 1e-9);  // continuous at |r| = 1
  EXPECT_DOUBLE_EQ(trilinear(0.25), 0.75);
  EXPECT_DOUBLE_EQ(trilinear(-1.5), 0.0);
}

namespace {

Grid grid(int n) {
  Grid g;
  g.nx = g.ny = g.nz = n;
  g.periodic[0] = true;
  g.periodic[1] = g.periodic[2] = false;
  return g;
}

// grid(n) with every `every`-th node dead (held in dead).
Grid grid_with_dead_nodes(int n, std::size_t every, std::vector<unsigned char>& dead) {
  Grid g = grid(n);
  dead.assign(std::size_t(n) * std::size_t(n) * std::size_t(n), 0);
  for (std::size_t m = 0; m < dead.size(); m += every)
    dead[m] = 1;
  g.dead = dead.data();
  return g;
}

struct Points {
  std::vector<double> x, y, z;
};

Points random_points(int count, double lo, double hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  Points p;
  for (int k = 0; k < count; ++k) {
    p.x.push_back(u(rng));
    p.y.push_back(u(rng));
    p.z.push_back(u(rng));
  }
  return p;
}

}  // namespace

// Three fields (or point values), one array per component, for the vector passes.
struct Three {
  std::vector<double> v[3];
  explicit Three(std::size_t n)
      : v{std::vector<double>(n), std::vector<double>(n), std::vector<double>(n)} {}
  Vector3 out() { return {{v[0].data(), v[1].data(), v[2].data()}}; }
  ConstVector3 in() const { return {{v[0].data(), v[1].data(), v[2].data()}}; }
  // The field in the lattice's precision (a copy, rounded where the fluid is single).
  LatticeVector3 lattice() const {
    for (int c = 0; c < 3; ++c)
      r[c].assign(v[c].begin(), v[c].end());
    return {{r[0].data(), r[1].data(), r[2].data()}};
  }
  mutable std::vector<lattice::real> r[3];
};

namespace {

// A smooth field, NaN at the dead nodes: a dead node counted by mistake, even with a zero
// weight, shows.
Three nan_where_dead(const std::vector<unsigned char>& dead) {
  Three field(dead.size());
  for (std::size_t n = 0; n < dead.size(); ++n)
    for (int a = 0; a < 3; ++a)
      field.v[a][n] = dead[n] ? std::nan("") : std::cos(0.37 * double(n) + a);
  return field;
}

// f() on `threads` OpenMP threads, the count before restored.
template <class F>
void on_threads(int threads, F&& f) {
  const int before = omp_get_max_threads();
  omp_set_num_threads(threads);
  f();
  omp_set_num_threads(before);
}

}  // namespace

TEST(Stencil, InterpolationIsExactForALinearField) {
  for (Kernel kernel : {Kernel::peskin4, Kernel::trilinear}) {
    const Grid g = grid(12);
    const Points p = random_points(50, 3.0, 8.0, 5);
    const Stencil s = build_stencil(g, p.x, p.y, p.z, kernel);
    // A different linear field in each component, its coefficients dyadic: the nodes' values are
    // exact in a float lattice too (-DRBCFLOW_SINGLE=ON).
    const double coef[3][4] = {
        {0.3125, 0.6875, -1.125, 0.1875}, {-2.0, 0.125, 0.375, 1.5}, {1.0, -0.625, 0.0, 0.875}};
    Three field(std::size_t(12 * 12 * 12));
    for (int z = 0; z < 12; ++z)
      for (int y = 0; y < 12; ++y)
        for (int x = 0; x < 12; ++x)
          for (int a = 0; a < 3; ++a)
            field.v[a][g.index(x, y, z)] =
                coef[a][0] + coef[a][1] * x + coef[a][2] * y + coef[a][3] * z;
    Three u(p.x.size());
    interpolate(s, field.lattice(), u.out());
    for (std::size_t k = 0; k < p.x.size(); ++k)
      for (int a = 0; a < 3; ++a)
        EXPECT_NEAR(u.v[a][k],
                    coef[a][0] + coef[a][1] * p.x[k] + coef[a][2] * p.y[k] + coef[a][3] * p.z[k],
                    1e-12);
  }
}

TEST(Stencil, SpreadingConservesForceAndIsTheAdjointOfInterpolation) {
  const Grid g = grid(12);
  const Points p = random_points(80, 2.0, 9.5, 11);
  const Stencil s = build_stencil(g, p.x, p.y, p.z, Kernel::peskin4);
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  Three G(p.x.size()), field(std::size_t(12 * 12 * 12));
  for (int a = 0; a < 3; ++a) {
    for (double& v : G.v[a])
      v = n(rng);
    for (double& v : field.v[a])
      v = double(lattice::real(n(rng)));  // the lattice's values (float in single)
  }
  Three spread_G(s.nodes.size()), u(p.x.size());
  spread(s, G.in(), spread_G.out());
  interpolate(s, field.lattice(), u.out());
  for (int a = 0; a < 3; ++a) {
    double total_points = 0, total_nodes = 0, lhs = 0, rhs = 0;
    for (std::size_t k = 0; k < p.x.size(); ++k) {
      total_points += G.v[a][k];
      lhs += u.v[a][k] * G.v[a][k];
    }
    for (std::size_t m = 0; m < s.nodes.size(); ++m) {
      total_nodes += spread_G.v[a][m];
      rhs += field.v[a][s.nodes[m]] * spread_G.v[a][m];
    }
    EXPECT_NEAR(total_nodes, total_points, 1e-12 * std::abs(total_points) + 1e-13);
    EXPECT_NEAR(lhs, rhs, 1e-12 * std::abs(lhs));
  }
}

TEST(Stencil, PeriodicInXAndRefusedOutsideTheBoxInY) {
  const Grid g = grid(8);
  // x = 0.2 reaches x = -1 -> 7 (periodic): the partition of unity still holds.
  const Stencil s = build_stencil(g, {0.2}, {4.0}, {4.0}, Kernel::peskin4);
  double sum = 0;
  for (double w : s.point_weight)
    sum += w;
  EXPECT_NEAR(sum, 1.0, 1e-14);
  EXPECT_THROW(build_stencil(g, {4.0}, {0.5}, {4.0}, Kernel::peskin4), std::invalid_argument);
}

TEST(Stencil, DeadNodesAreSkipped) {
  Grid g = grid(8);
  std::vector<unsigned char> dead(512, 0);
  dead[g.index(4, 4, 4)] = 1;
  g.dead = dead.data();
  const Stencil s = build_stencil(g, {4.0}, {4.0}, {4.0}, Kernel::peskin4);
  for (std::size_t node : s.nodes)
    EXPECT_NE(node, g.index(4, 4, 4));
  EXPECT_EQ(s.nodes.size(), 26u);  // 3^3 nonzero weights at integer positions, minus the dead one
}

// The arrays of two stencils, all equal (the weights bit for bit).
void expect_same_stencil(const Stencil& a, const Stencil& b) {
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.point_begin, b.point_begin);
  EXPECT_EQ(a.point_node, b.point_node);
  EXPECT_EQ(a.point_weight, b.point_weight);
  EXPECT_EQ(a.nodes, b.nodes);
  EXPECT_EQ(a.node_begin, b.node_begin);
  EXPECT_EQ(a.node_point, b.node_point);
  EXPECT_EQ(a.node_weight, b.node_weight);
  EXPECT_EQ(a.node_entry, b.node_entry);
}

// A cell's vertices move by far less than a spacing a step: where each stays in its lattice cell
// the weights alone are computed again, and the stencil is the one a build gives; where one
// leaves its cell, or gets a zero weight, the update refuses and leaves the stencil as it was.
TEST(Stencil, WeightsOfPointsThatStayInTheirCellsAreUpdatedAsABuildGivesThem) {
  std::vector<unsigned char> dead;
  const Grid g = grid_with_dead_nodes(12, 11, dead);
  for (const Kernel kernel : {Kernel::trilinear, Kernel::peskin4}) {
    Points p = random_points(200, 2.1, 9.9, 5);
    p.x[0] = 11.6;  // its kernel wraps across the periodic x boundary
    Stencil s = build_stencil(g, p.x, p.y, p.z, kernel);
    const std::vector<double> first = s.point_weight;
    std::mt19937 rng(8);
    std::uniform_real_distribution<double> step(-0.01, 0.01);
    for (int steps = 0; steps < 5; ++steps) {
      for (std::vector<double>* c : {&p.x, &p.y, &p.z})
        for (double& v : *c) {
          const double w = v + step(rng);
          if (std::floor(w) == std::floor(v) && w != std::floor(w)) v = w;  // in its cell
        }
      ASSERT_TRUE(update_stencil_weights(g, p.x, p.y, p.z, kernel, s));
      const Stencil fresh = build_stencil(g, p.x, p.y, p.z, kernel);
      expect_same_stencil(s, fresh);
    }
    EXPECT_NE(s.point_weight, first);  // the weights did change
    const Stencil before = s;
    for (const double to : {std::floor(p.y[7]) + 1.02, std::floor(p.y[7])}) {
      Points q = p;
      q.y[7] = to;  // into the next cell along y; onto a node (a zero weight)
      EXPECT_FALSE(update_stencil_weights(g, q.x, q.y, q.z, kernel, s));
      expect_same_stencil(s, before);
    }
    EXPECT_FALSE(update_stencil_weights(g, {5.5}, {5.5}, {5.5}, kernel, s));  // other points
    expect_same_stencil(s, before);
    Points q = p;
    q.y[3] = 11.5;  // its kernel beyond the wall face at y = 11: as build_stencil, an error
    EXPECT_THROW(update_stencil_weights(g, q.x, q.y, q.z, kernel, s), std::invalid_argument);
    expect_same_stencil(s, before);
  }
}

TEST(Stencil, OneAndTwoThreadsSpreadIdentically) {
  const Grid g = grid(16);
  const Points p = random_points(400, 2.0, 13.0, 17);
  const Stencil s = build_stencil(g, p.x, p.y, p.z, Kernel::peskin4);
  Three G(p.x.size());
  for (std::size_t k = 0; k < p.x.size(); ++k)
    for (int a = 0; a < 3; ++a)
      G.v[a][k] = std::sin(double(3 * k + std::size_t(a)));
  Three one(s.nodes.size()), two(s.nodes.size());
  on_threads(1, [&] { spread(s, G.in(), one.out()); });
  on_threads(2, [&] { spread(s, G.in(), two.out()); });
  for (int a = 0; a < 3; ++a)
    for (std::size_t m = 0; m < s.nodes.size(); ++m)
      ASSERT_EQ(one.v[a][m], two.v[a][m]);
}

TEST(SeparableStencil, InterpolatesAsTheStencil) {
  // Points across the periodic x boundary and next to dead nodes; a field that is NaN at the dead
  // nodes, so that a dead node counted by mistake, even with a zero weight, would show.
  std::vector<unsigned char> dead;
  const Grid g = grid_with_dead_nodes(16, 7, dead);
  Points p = random_points(300, 2.0, 13.0, 23);
  p.x.push_back(0.3);  // reaches x = -1 -> 15
  p.y.push_back(6.0);  // an integer coordinate: zero weights at distance 2
  p.z.push_back(7.5);
  const Stencil s = build_stencil(g, p.x, p.y, p.z, Kernel::peskin4);
  const SeparableStencil sep = build_separable_stencil(g, p.x, p.y, p.z);
  std::size_t rows = 0;  // points whose x nodes are a line of 4 (the others' loaded one by one)
  for (const SeparableStencil::Point& q : sep.points)
    rows += q.row ? 1 : 0;
  EXPECT_GT(rows, 250u);
  // Held in the order of their first node in memory; index is the number as given.
  std::vector<bool> seen(p.x.size(), false);
  for (std::size_t k = 0; k < sep.points.size(); ++k) {
    const SeparableStencil::Point& q = sep.points[k];
    ASSERT_LT(q.index, p.x.size());
    EXPECT_FALSE(seen[q.index]);
    seen[q.index] = true;
    if (k > 0) {
      const SeparableStencil::Point& before = sep.points[k - 1];
      EXPECT_LE(before.z[0] + before.y[0] + before.x[0], q.z[0] + q.y[0] + q.x[0]);
    }
    if (q.index == p.x.size() - 1) {
      EXPECT_FALSE(q.row);  // its x nodes wrap: 15, 0, 1, 2
    }
  }
  const Three field = nan_where_dead(dead);
  Three u(p.x.size()), v(p.x.size());
  interpolate(s, field.lattice(), u.out());
  interpolate(sep, field.lattice(), v.out());
  for (int a = 0; a < 3; ++a)
    for (std::size_t k = 0; k < p.x.size(); ++k)
      ASSERT_NEAR(u.v[a][k], v.v[a][k], 1e-15) << "point " << k;  // round-off (FMA or not)
  EXPECT_THROW(build_separable_stencil(g, {4.0}, {0.5}, {4.0}), std::invalid_argument);
}

TEST(SeparableStencil, RunsAlongXInterpolateAsTheStencil) {
  // Lines of points one node apart along x, as a pipe's rings in a straight stretch: line A at
  // integer x with one of its 16 lines dead from x = 30 on, B at fractional x longer than a run
  // may be, C across the periodic x boundary; and scattered points besides.
  const int n = 72;
  Grid g = grid(n);
  std::vector<unsigned char> dead(std::size_t(n) * std::size_t(n) * std::size_t(n), 0);
  for (int x = 30; x < n; ++x)
    dead[g.index(x, 8, 9)] = 1;  // on A's line (ky, kz) = (1, 1): y nodes 7-10, z nodes 8-11
  g.dead = dead.data();
  Points p;
  const auto line = [&](Points& to, double x0, int count, double y, double z) {
    for (int i = 0; i < count; ++i) {
      to.x.push_back(std::fmod(x0 + i, double(n)));
      to.y.push_back(y);
      to.z.push_back(z);
    }
  };
  line(p, 2.0, 50, 8.3, 9.6);     // A: points x = 2 .. 51, nodes x - 1 .. x + 2
  line(p, 3.25, 65, 40.5, 21.0);  // B
  line(p, 60.5, 20, 25.1, 50.7);  // C: x = 60.5 .. 79.5 -> 7.5
  const Points scattered = random_points(100, 2.5, 60.0, 31);
  for (std::size_t k = 0; k < scattered.x.size(); ++k)
    line(p, scattered.x[k], 1, scattered.y[k], scattered.z[k]);
  const Stencil s = build_stencil(g, p.x, p.y, p.z, Kernel::peskin4);
  const SeparableStencil sep = build_separable_stencil(g, p.x, p.y, p.z);

  // Every point once, in a run or on its own.
  ASSERT_EQ(sep.size(), p.x.size());
  std::vector<int> seen(p.x.size(), 0);
  for (const SeparableStencil::Point& q : sep.points)
    ++seen[q.index];
  for (std::uint32_t k : sep.run_index)
    ++seen[k];
  for (std::size_t k = 0; k < p.x.size(); ++k)
    ASSERT_EQ(seen[k], 1) << "point " << k;
  // A: a run's columns are all 4 nodes of each point, x - 1 .. x + 2 (the last with a zero
  // weight: still read, so still live): x = 2 .. 27 reach columns up to 29, x = 31 .. 51 have
  // the dead line at every column, x = 28 .. 30 mix: 26 + 21 in two runs. B: 65 points, cut at
  // kMaxRun = 61, then 4 (kMinRun). C: the points whose 4 nodes do not wrap, x = 60.5 .. 69.5
  // before the wrap (10) and x = 1.5 .. 7.5 after it (7).
  std::vector<std::uint32_t> counts;
  for (const SeparableStencil::Run& r : sep.runs) {
    counts.push_back(r.count);
    const std::uint32_t* k = sep.run_index.data() + r.point;
    for (std::uint32_t i = 1; i < r.count; ++i)
      EXPECT_EQ(p.x[k[i]], p.x[k[i - 1]] + 1.0);  // one node apart along x, in order
    EXPECT_LE(r.line_end - r.line_begin, 16u);
  }
  std::sort(counts.begin(), counts.end());
  EXPECT_EQ(counts, (std::vector<std::uint32_t>{4, 7, 10, 21, 26, 61}));

  const Three field = nan_where_dead(dead);
  Three u(p.x.size()), one(p.x.size()), two(p.x.size());
  interpolate(s, field.lattice(), u.out());
  on_threads(1, [&] { interpolate(sep, field.lattice(), one.out()); });
  on_threads(2, [&] { interpolate(sep, field.lattice(), two.out()); });
  for (int a = 0; a < 3; ++a)
    for (std::size_t k = 0; k < p.x.size(); ++k) {
      ASSERT_NEAR(u.v[a][k], one.v[a][k], 1e-15) << "point " << k;  // round-off: another order
      ASSERT_EQ(one.v[a][k], two.v[a][k]) << "point " << k;
    }

  // y periodic: a line whose nodes wrap in y (y = 0.5: nodes 71, 0, 1, 2) is one run too.
  Grid periodic = g;
  periodic.periodic[1] = true;
  Points q;
  line(q, 5.0, 20, 0.5, 30.3);
  const Stencil sq = build_stencil(periodic, q.x, q.y, q.z, Kernel::peskin4);
  const SeparableStencil sepq = build_separable_stencil(periodic, q.x, q.y, q.z);
  ASSERT_EQ(sepq.runs.size(), 1u);
  EXPECT_EQ(sepq.runs[0].count, 20u);
  EXPECT_TRUE(sepq.points.empty());
  Three uq(q.x.size()), vq(q.x.size());
  interpolate(sq, field.lattice(), uq.out());
  interpolate(sepq, field.lattice(), vq.out());
  for (int a = 0; a < 3; ++a)
    for (std::size_t k = 0; k < q.x.size(); ++k)
      ASSERT_NEAR(uq.v[a][k], vq.v[a][k], 1e-15) << "point " << k;
}
