#pragma once
// The membrane's triangulation (paper Section 2.1): each face of a regular octahedron split into
// 4^n triangles, the vertices projected onto the unit sphere. Topology only, plus the unit-sphere
// points that the shapes of shape.hpp map to a cell.
#include <array>
#include <span>
#include <vector>

#include "membrane/vec3.hpp"

namespace membrane {

// Vertex indices, counter-clockwise seen from outside, so that (b - a) x (c - a) points outward.
using Triangle = std::array<int, 3>;
// A spring of Eq. 2: its two vertices, a < b.
using Edge = std::array<int, 2>;

// Items per vertex in compressed form: those of vertex v are items[offsets[v] .. offsets[v + 1]).
struct Adjacency {
  std::vector<int> offsets;
  std::vector<int> items;

  std::span<const int> of(int v) const {
    return std::span<const int>(items).subspan(offsets[v], offsets[v + 1] - offsets[v]);
  }
};

struct Mesh {
  int subdivisions = 0;
  std::vector<Vec3> unit_points;  // on the unit sphere, one per vertex
  std::vector<Triangle> triangles;
  std::vector<Edge> edges;
  // The two triangles of each edge: [0] the one in which the edge runs a -> b, [1] b -> a.
  std::vector<std::array<int, 2>> edge_triangles;
  // The vertex opposite the edge in each of those two triangles.
  std::vector<std::array<int, 2>> edge_opposite;
  Adjacency vertex_triangles;
  Adjacency vertex_edges;

  int vertex_count() const { return int(unit_points.size()); }
};

inline constexpr int max_subdivisions = 6;

// The octahedron mesh with 4^n triangles per face: 4^(n+1) + 2 vertices, 8 * 4^n triangles,
// 12 * 4^n edges (n = 3: 258, 512, 768, the paper's N_p = 258). Throws std::invalid_argument for
// n outside 0..max_subdivisions.
Mesh octahedron_sphere(int subdivisions);

}  // namespace membrane
