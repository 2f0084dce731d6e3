#include "membrane/mesh.hpp"

#include <cstdint>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace membrane {

namespace {

// A key for the unordered vertex pair {a, b}.
std::int64_t pair_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (std::int64_t(a) << 32) | std::int64_t(b);
}

// Splits every triangle into four at its edge midpoints (flat: the points stay on the
// octahedron's faces until the projection), keeping the orientation.
void subdivide(std::vector<Vec3>& points, std::vector<Triangle>& triangles) {
  std::unordered_map<std::int64_t, int> midpoint_of;
  auto midpoint = [&](int a, int b) {
    const auto [it, added] = midpoint_of.try_emplace(pair_key(a, b), int(points.size()));
    if (added) points.push_back(0.5 * (points[a] + points[b]));
    return it->second;
  };
  std::vector<Triangle> finer;
  finer.reserve(4 * triangles.size());
  for (const auto [a, b, c] : triangles) {
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    finer.push_back({a, ab, ca});
    finer.push_back({ab, b, bc});
    finer.push_back({ca, bc, c});
    finer.push_back({ab, bc, ca});
  }
  triangles = std::move(finer);
}

// Edges from the triangles; each must appear once in each direction (closed, consistently
// oriented surface).
void build_edges(Mesh& m) {
  std::unordered_map<std::int64_t, int> edge_of;
  constexpr int none = -1;
  for (int t = 0; t < int(m.triangles.size()); ++t) {
    const Triangle& tri = m.triangles[t];
    for (int s = 0; s < 3; ++s) {
      const int from = tri[s], to = tri[(s + 1) % 3], opposite = tri[(s + 2) % 3];
      const auto [it, added] = edge_of.try_emplace(pair_key(from, to), int(m.edges.size()));
      if (added) {
        m.edges.push_back({std::min(from, to), std::max(from, to)});
        m.edge_triangles.push_back({none, none});
        m.edge_opposite.push_back({none, none});
      }
      const int side = from < to ? 0 : 1;
      if (m.edge_triangles[it->second][side] != none)
        throw std::logic_error("mesh: edge used twice in the same direction");
      m.edge_triangles[it->second][side] = t;
      m.edge_opposite[it->second][side] = opposite;
    }
  }
  for (const auto& two : m.edge_triangles)
    if (two[0] == none || two[1] == none) throw std::logic_error("mesh: open edge");
}

// Compressed lists of the items (triangles or edges) that hold each vertex.
template <std::size_t K>
Adjacency build_adjacency(int vertices, const std::vector<std::array<int, K>>& items) {
  Adjacency adj;
  adj.offsets.assign(vertices + 1, 0);
  for (const auto& item : items)
    for (int v : item)
      ++adj.offsets[v + 1];
  for (int v = 0; v < vertices; ++v)
    adj.offsets[v + 1] += adj.offsets[v];
  adj.items.resize(adj.offsets[vertices]);
  std::vector<int> next(adj.offsets.begin(), adj.offsets.end() - 1);
  for (int i = 0; i < int(items.size()); ++i)
    for (int v : items[i])
      adj.items[next[v]++] = i;
  return adj;
}

}  // namespace

Mesh octahedron_sphere(int subdivisions) {
  if (subdivisions < 0 || subdivisions > max_subdivisions) {
    throw std::invalid_argument("subdivisions " + std::to_string(subdivisions) + " outside 0.." +
                                std::to_string(max_subdivisions));
  }
  Mesh m;
  m.subdivisions = subdivisions;
  // +x, -x, +y, -y, +z, -z and the eight faces, counter-clockwise seen from outside.
  m.unit_points = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int level = 0; level < subdivisions; ++level)
    subdivide(m.unit_points, m.triangles);
  for (Vec3& p : m.unit_points)
    p = normalized(p);  // radial projection onto the sphere
  build_edges(m);
  m.vertex_triangles = build_adjacency(m.vertex_count(), m.triangles);
  m.vertex_edges = build_adjacency(m.vertex_count(), m.edges);
  return m;
}

}  // namespace membrane
