// The octahedron mesh (paper Section 2.1): counts, closed and consistently oriented surface,
// adjacency lists.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <stdexcept>

#include "membrane/mesh.hpp"

using membrane::Mesh;
using membrane::octahedron_sphere;

TEST(Mesh, ThreeSubdivisionsGiveThePapersCounts) {
  const Mesh m = octahedron_sphere(3);
  EXPECT_EQ(m.vertex_count(), 258);  // the paper's N_p
  EXPECT_EQ(m.triangles.size(), 512u);
  EXPECT_EQ(m.edges.size(), 768u);
}

class MeshLevel : public ::testing::TestWithParam<int> {};

TEST_P(MeshLevel, CountsAndEulerCharacteristic) {
  const int n = GetParam();
  const Mesh m = octahedron_sphere(n);
  const int four_n = 1 << (2 * n);
  EXPECT_EQ(m.vertex_count(), 4 * four_n + 2);
  EXPECT_EQ(int(m.triangles.size()), 8 * four_n);
  EXPECT_EQ(int(m.edges.size()), 12 * four_n);
  EXPECT_EQ(m.vertex_count() - int(m.edges.size()) + int(m.triangles.size()), 2);
}

TEST_P(MeshLevel, PointsLieOnTheUnitSphereAndNormalsPointOutward) {
  const Mesh m = octahedron_sphere(GetParam());
  for (const auto& p : m.unit_points)
    EXPECT_NEAR(membrane::norm(p), 1.0, 1e-15);
  for (const auto [a, b, c] : m.triangles) {
    const auto& pa = m.unit_points[a];
    const auto n = cross(m.unit_points[b] - pa, m.unit_points[c] - pa);
    EXPECT_GT(dot(n, pa + m.unit_points[b] + m.unit_points[c]), 0.0);
  }
}

TEST_P(MeshLevel, EveryEdgeHasTwoTrianglesOneInEachDirection) {
  const Mesh m = octahedron_sphere(GetParam());
  std::set<std::pair<int, int>> unique;
  for (std::size_t e = 0; e < m.edges.size(); ++e) {
    const auto [a, b] = m.edges[e];
    EXPECT_LT(a, b);
    EXPECT_TRUE(unique.insert({a, b}).second) << "edge listed twice";
    ASSERT_NE(m.edge_triangles[e][0], m.edge_triangles[e][1]);
    for (int side = 0; side < 2; ++side) {
      const auto& t = m.triangles[m.edge_triangles[e][side]];
      const int from = side == 0 ? a : b, to = side == 0 ? b : a;
      // The triangle runs from -> to, and its third vertex is the listed opposite one.
      const int s = int(std::find(t.begin(), t.end(), from) - t.begin());
      ASSERT_LT(s, 3);
      EXPECT_EQ(t[(s + 1) % 3], to);
      EXPECT_EQ(t[(s + 2) % 3], m.edge_opposite[e][side]);
    }
  }
}

TEST_P(MeshLevel, AdjacencyListsMatchTheTrianglesAndEdges) {
  const Mesh m = octahedron_sphere(GetParam());
  std::size_t triangle_slots = 0, edge_slots = 0;
  for (int v = 0; v < m.vertex_count(); ++v) {
    const auto tris = m.vertex_triangles.of(v);
    const auto edges = m.vertex_edges.of(v);
    triangle_slots += tris.size();
    edge_slots += edges.size();
    for (int t : tris) {
      const auto& tri = m.triangles[t];
      EXPECT_NE(std::find(tri.begin(), tri.end(), v), tri.end());
    }
    for (int e : edges)
      EXPECT_TRUE(m.edges[e][0] == v || m.edges[e][1] == v);
    // Valence 4 at the octahedron's six corners, 6 everywhere else.
    const std::size_t valence = v < 6 ? 4 : 6;
    EXPECT_EQ(edges.size(), valence);
    EXPECT_EQ(tris.size(), valence);
  }
  EXPECT_EQ(triangle_slots, 3 * m.triangles.size());
  EXPECT_EQ(edge_slots, 2 * m.edges.size());
}

INSTANTIATE_TEST_SUITE_P(Subdivisions, MeshLevel,
                         ::testing::Range(0, membrane::max_subdivisions + 1),
                         [](const ::testing::TestParamInfo<int>& p) {
                           return std::string("n").append(std::to_string(p.param));
                         });

TEST(Mesh, SubdivisionsOutsideTheRangeAreRejected) {
  EXPECT_THROW(octahedron_sphere(-1), std::invalid_argument);
  EXPECT_THROW(octahedron_sphere(7), std::invalid_argument);
}
