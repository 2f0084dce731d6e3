// phi's stochastic rounding to float (fluid/rounding.hpp): a float neighbour, exactly; up with
// the probability that makes it right on average; the same for a node and step on any path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <set>

#include "fluid/rounding.hpp"
#include "lattice/lanes.hpp"
#include "lattice/slab.hpp"

namespace {

// The floats below and above v in magnitude (v > 0).
std::pair<double, double> float_neighbours(double v) {
  float f = float(v);
  if (double(f) > v) f = std::nextafter(f, 0.0f);
  return {double(f), double(std::nextafter(f, 1.0f))};
}

TEST(StochasticRounding, GivesOneOfTheTwoFloatsAroundTheValueExactly) {
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> phi(0.005, 0.12);
  for (int i = 0; i < 20000; ++i) {
    const double v = phi(gen);
    const double r = fluid::round_stochastic(v, std::uint64_t(i), fluid::rounding_seed(3));
    const auto [below, above] = float_neighbours(v);
    EXPECT_EQ(double(float(r)), r);
    EXPECT_TRUE(r == below || r == above) << v;
    // Negative values: the magnitude's rounding, its sign kept.
    const double n = fluid::round_stochastic(-v, std::uint64_t(i), fluid::rounding_seed(3));
    EXPECT_EQ(n, -r);
  }
  // A float stays itself.
  EXPECT_EQ(fluid::round_stochastic(double(0.0113f), std::uint64_t(5), 9), double(0.0113f));
}

// The carry into the exponent: the double just below 1/16 rounds to 1/16 (its low bits all but
// full), exactly; zero keeps its sign.
TEST(StochasticRounding, CarriesIntoTheExponentAndKeepsZeroAsItIs) {
  const double v = std::nextafter(0.0625, 0.0);
  for (std::uint64_t key = 0; key < 1000; ++key) {
    const double r = fluid::round_stochastic(v, key, fluid::rounding_seed(1));
    EXPECT_TRUE(r == 0.0625 || r == double(std::nextafter(0.0625f, 0.0f))) << key;
  }
  EXPECT_EQ(fluid::round_stochastic(v, std::uint64_t(3), fluid::rounding_seed(1)), 0.0625);
  EXPECT_EQ(fluid::round_stochastic(0.0, std::uint64_t(3), 5), 0.0);
  EXPECT_TRUE(std::signbit(fluid::round_stochastic(-0.0, std::uint64_t(3), 5)));
}

// A node's key is the whole box's on every slab of a split (2 and 3 ranks), and the fast
// kernel's row_key + x gives it for the owned nodes: a node draws the same bits however the box
// is split. Every node of the whole box has a key of its own.
TEST(StochasticRounding, NodeKeysAreTheWholeBoxsOnEverySlab) {
  constexpr int nx = 24, ny = 5, nz = 3;
  const lattice::Slab whole;
  std::set<std::uint64_t> keys;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        keys.insert(fluid::node_key(whole, nx, ny, x, y, z));
        EXPECT_EQ(fluid::row_key(whole, nx, ny, y, z) + std::uint64_t(x),
                  fluid::node_key(whole, nx, ny, x, y, z));
      }
  EXPECT_EQ(keys.size(), std::size_t(nx * ny * nz));
  for (const int ranks : {2, 3})
    for (int r = 0; r < ranks; ++r) {
      const lattice::Slab s = lattice::split_x(nx, ranks, r);
      const int local_nx = s.count + 2 * s.halo;
      for (int z = 0; z < nz; ++z)
        for (int y = 0; y < ny; ++y)
          for (int x = s.halo; x < s.halo + s.count; ++x) {
            const std::uint64_t k = fluid::node_key(s, local_nx, ny, x, y, z);
            EXPECT_EQ(k, fluid::node_key(whole, nx, ny, s.first + x - s.halo, y, z));
            EXPECT_EQ(fluid::row_key(s, local_nx, ny, y, z) + std::uint64_t(x), k);
          }
    }
}

// A value 0.3 of the way between two floats, rounded at 200 000 nodes (or steps): up at 30 % of
// them, so that the mean is the value; the nearest float would be 0.3 spacings below it, every
// time. This is what keeps phi's sub-spacing changes.
TEST(StochasticRounding, IsRightOnAverage) {
  const auto [below, above] = float_neighbours(0.0113);
  const double spacing = above - below, v = below + 0.3 * spacing;
  constexpr int n = 200000;
  for (const bool over_steps : {false, true}) {
    int up = 0;
    for (int i = 0; i < n; ++i) {
      const double r = over_steps
                           ? fluid::round_stochastic(v, std::uint64_t(12345), fluid::rounding_seed(i))
                           : fluid::round_stochastic(v, std::uint64_t(i), fluid::rounding_seed(0));
      up += r == above;
    }
    // 0.3 +- 4 sigma of a binomial's fraction (sigma = 0.001).
    EXPECT_NEAR(double(up) / n, 0.3, 0.0041) << (over_steps ? "over steps" : "over nodes");
  }
}

// The pull's vectors round lane by lane as a node alone does (the same node keys, the same
// bits), so that a node's phi does not depend on which path took it.
TEST(StochasticRounding, VectorLanesAreTheNodesAlone) {
  using V = lattice::Lanes<4>::D;
  using K = lattice::Lanes<4>::K;
  const V v = {0.0113 + 1e-12, 0.05 + 3e-11, 0.0971 - 7e-12, 0.02 + 1.1e-10};
  const std::uint64_t key = 987654321, seed = fluid::rounding_seed(42);
  const V r = fluid::round_stochastic(v, K{key, key + 1, key + 2, key + 3}, seed);
  for (int i = 0; i < 4; ++i)
    EXPECT_EQ(r[i], fluid::round_stochastic(v[i], key + std::uint64_t(i), seed)) << i;
}

// The decisions change with the node and with the step: over 64 nodes, or over 64 steps of one
// node, a value between two floats is rounded both ways.
TEST(StochasticRounding, DependsOnTheNodeAndTheStep) {
  const auto [below, above] = float_neighbours(0.05);
  const double v = 0.5 * (below + above);
  int up_nodes = 0, up_steps = 0;
  for (int i = 0; i < 64; ++i) {
    up_nodes += fluid::round_stochastic(v, std::uint64_t(i), fluid::rounding_seed(0)) == above;
    up_steps += fluid::round_stochastic(v, std::uint64_t(0), fluid::rounding_seed(i)) == above;
  }
  EXPECT_GT(up_nodes, 10);
  EXPECT_LT(up_nodes, 54);
  EXPECT_GT(up_steps, 10);
  EXPECT_LT(up_steps, 54);
}

}  // namespace
