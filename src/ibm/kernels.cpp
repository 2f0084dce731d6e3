#include "ibm/kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "lattice/lanes.hpp"

namespace ibm {

double peskin4(double r) {
  const double a = std::abs(r);
  if (a <= 1.0) return (3.0 - 2.0 * a + std::sqrt(1.0 + 4.0 * a - 4.0 * a * a)) / 8.0;
  if (a < 2.0)
    return (5.0 - 2.0 * a - std::sqrt(std::max(0.0, -7.0 + 12.0 * a - 4.0 * a * a))) / 8.0;
  return 0.0;
}

double trilinear(double r) {
  const double a = std::abs(r);
  return a < 1.0 ? 1.0 - a : 0.0;
}

namespace {

// The nodes j with a nonzero weight along one axis for a point at coordinate c.
struct Axis1D {
  int first;
  int count;
  double w[4];
};

Axis1D axis_weights(double c, Kernel kernel) {
  Axis1D a{};
  const int reach = kernel == Kernel::peskin4 ? 2 : 1;
  a.first = int(std::floor(c)) - reach + 1;
  a.count = 2 * reach;
  for (int k = 0; k < a.count; ++k) {
    const double r = (a.first + k) - c;
    a.w[k] = kernel == Kernel::peskin4 ? peskin4(r) : trilinear(r);
  }
  return a;
}

int wrap_or_throw(int j, int n, bool periodic, int axis) {
  if (j >= 0 && j < n) return j;
  if (!periodic) {
    throw std::invalid_argument("immersed boundary: a point's kernel leaves the box along " +
                                std::string(1, "xyz"[axis]));
  }
  return ((j % n) + n) % n;
}

// The local x of the node a kernel reaches at global x, or -1 where another slab owns it.
int x_node(const Grid& g, int gx) {
  if (!g.slab.split()) return wrap_or_throw(gx, g.nx, g.periodic[0], 0);
  return g.slab.local(gx);
}

}  // namespace

Stencil build_stencil(const Grid& grid, const std::vector<double>& x, const std::vector<double>& y,
                      const std::vector<double>& z, Kernel kernel) {
  Stencil s;
  build_stencil(grid, x, y, z, kernel, s);
  return s;
}

namespace {

// entry(node, w) for each node that point k reaches with a nonzero weight w (Eq. 18), in the
// order of kz, ky, kx, skipping other slabs' nodes and dead ones.
template <class Entry>
void point_entries(const Grid& grid, double x, double y, double z, Kernel kernel, Entry&& entry) {
  const Axis1D a[3] = {axis_weights(x, kernel), axis_weights(y, kernel), axis_weights(z, kernel)};
  for (int kz = 0; kz < a[2].count; ++kz)
    for (int ky = 0; ky < a[1].count; ++ky)
      for (int kx = 0; kx < a[0].count; ++kx) {
        const double w = a[0].w[kx] * a[1].w[ky] * a[2].w[kz];  // Eq. 18
        if (w == 0.0) continue;
        const int j[3] = {x_node(grid, a[0].first + kx),
                          wrap_or_throw(a[1].first + ky, grid.ny, grid.periodic[1], 1),
                          wrap_or_throw(a[2].first + kz, grid.nz, grid.periodic[2], 2)};
        if (j[0] < 0) continue;  // another slab's node
        const std::size_t node = grid.index(j[0], j[1], j[2]);
        if (grid.dead && grid.dead[node]) continue;
        entry(node, w);
      }
}

}  // namespace

void build_stencil(const Grid& grid, const std::vector<double>& x, const std::vector<double>& y,
                   const std::vector<double>& z, Kernel kernel, Stencil& s) {
  s.points = x.size();
  s.point_begin.clear();
  s.point_node.clear();
  s.point_weight.clear();
  s.nodes.clear();
  s.node_begin.clear();
  s.node_point.clear();
  s.node_weight.clear();
  s.node_entry.clear();
  s.work_point.clear();
  s.point_begin.push_back(0);
  for (std::size_t k = 0; k < s.points; ++k) {
    point_entries(grid, x[k], y[k], z[k], kernel, [&](std::size_t node, double w) {
      s.point_node.push_back(node);
      s.point_weight.push_back(w);
      s.work_point.push_back(std::uint32_t(k));
    });
    s.point_begin.push_back(s.point_node.size());
  }
  // The transpose, grouped by node in increasing node order, each node's entries in their order:
  // (node, entry) pairs sorted as one 64-bit key each (the box's nodes and the entries fit 32
  // bits: checked).
  if ((std::size_t(grid.pitch()) * std::size_t(grid.ny) * std::size_t(grid.nz)) >> 32 ||
      s.point_node.size() >> 32 || s.points >> 32)
    throw std::invalid_argument("a stencil of 2^32 or more nodes, entries or points");
  s.work.resize(s.point_node.size());
  for (std::size_t e = 0; e < s.point_node.size(); ++e)
    s.work[e] = (std::uint64_t(s.point_node[e]) << 32) | e;
  std::sort(s.work.begin(), s.work.end());
  for (const std::uint64_t key : s.work) {
    const std::size_t e = key & 0xffffffffu, node = key >> 32;
    if (s.nodes.empty() || s.nodes.back() != node) {
      s.nodes.push_back(node);
      s.node_begin.push_back(s.node_point.size());
    }
    s.node_point.push_back(s.work_point[e]);
    s.node_weight.push_back(s.point_weight[e]);
    s.node_entry.push_back(std::uint32_t(e));
  }
  s.node_begin.push_back(s.node_point.size());
  s.work_weight.resize(s.point_weight.size());  // for update_stencil_weights: no allocation there
}

bool update_stencil_weights(const Grid& grid, const std::vector<double>& x,
                            const std::vector<double>& y, const std::vector<double>& z,
                            Kernel kernel, Stencil& s) {
  if (x.size() != s.points || s.point_begin.size() != s.points + 1) return false;
  // The points' entries against the stencil's, their weights into work_weight until all match.
  std::vector<double>& w = s.work_weight;
  w.resize(s.point_weight.size());
  bool same = true;
  std::size_t e = 0;
  for (std::size_t k = 0; k < s.points && same; ++k) {
    point_entries(grid, x[k], y[k], z[k], kernel, [&](std::size_t node, double weight) {
      same = same && e < s.point_begin[k + 1] && s.point_node[e] == node;
      if (same) w[e] = weight;
      ++e;
    });
    same = same && e == s.point_begin[k + 1];
  }
  if (!same) return false;
  std::swap(s.point_weight, w);
  for (std::size_t j = 0; j < s.node_entry.size(); ++j)
    s.node_weight[j] = s.point_weight[s.node_entry[j]];
  return true;
}

// The nodes of point k + 8 are prefetched: a cell's vertices reach nodes scattered over the
// lattice, which the step before has left in memory, not in cache (a cell of 258 vertices: its
// velocity and V interpolated in 54 us a step on 2 threads, 24 us with this, on AMD Zen 5).
void interpolate(const Stencil& s, LatticeVector3 field, Vector3 at_points) {
  constexpr std::size_t ahead = 8;
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < s.points; ++k) {
    double u0 = 0, u1 = 0, u2 = 0;
    if (k + ahead < s.points)
      for (std::size_t e = s.point_begin[k + ahead]; e < s.point_begin[k + ahead + 1]; ++e)
        for (int c = 0; c < 3; ++c)
          __builtin_prefetch(field.c[c] + s.point_node[e]);
    for (std::size_t e = s.point_begin[k]; e < s.point_begin[k + 1]; ++e) {
      const std::size_t n = s.point_node[e];
      const double w = s.point_weight[e];
      u0 += field.c[0][n] * w;
      u1 += field.c[1][n] * w;
      u2 += field.c[2][n] * w;
    }
    at_points.c[0][k] = u0;
    at_points.c[1][k] = u1;
    at_points.c[2][k] = u2;
  }
}

namespace {

// Which of point p's 16 lines (bit ky + 4 kz) are live at column x: a nonzero w_y w_z on a node
// that is not dead.
unsigned line_mask(const Grid& grid, const SeparableStencil::Point& p, std::uint64_t x) {
  unsigned m = 0;
  for (int kz = 0; kz < 4; ++kz)
    for (int ky = 0; ky < 4; ++ky) {
      if (p.wy[ky] * p.wz[kz] == 0.0) continue;
      if (grid.dead && grid.dead[x + p.y[ky] + p.z[kz]]) continue;
      m |= 1u << (ky + 4 * kz);
    }
  return m;
}

// The bytes that points of one run share: their nodes in y and z and all their weights.
int compare_lines(const SeparableStencil::Point& a, const SeparableStencil::Point& b) {
  if (int c = std::memcmp(a.y, b.y, sizeof a.y)) return c;
  if (int c = std::memcmp(a.z, b.z, sizeof a.z)) return c;
  if (int c = std::memcmp(a.wx, b.wx, sizeof a.wx)) return c;
  if (int c = std::memcmp(a.wy, b.wy, sizeof a.wy)) return c;
  return std::memcmp(a.wz, b.wz, sizeof a.wz);
}

// Moves the points that form runs (SeparableStencil::Run) out of s.points into s.runs: the
// points that are lines of 4 nodes, grouped by their lines and weights and sorted along x, cut
// into runs where a column's live lines change (a dead node comes or goes) or at kMaxRun.
void find_runs(const Grid& grid, SeparableStencil& s) {
  using Point = SeparableStencil::Point;
  const std::vector<Point>& p = s.points;
  std::vector<std::uint32_t> c;
  for (std::uint32_t k = 0; k < p.size(); ++k)
    if (p[k].row) c.push_back(k);
  std::sort(c.begin(), c.end(), [&](std::uint32_t a, std::uint32_t b) {
    const int order = compare_lines(p[a], p[b]);
    return order != 0 ? order < 0 : p[a].x[0] < p[b].x[0];
  });
  struct Found {
    std::uint64_t first_node;
    std::size_t begin;  // in c
    std::uint32_t count;
    unsigned mask;
  };
  std::vector<Found> found;
  for (std::size_t a = 0; a < c.size();) {
    std::size_t b = a + 1;  // [a, b): the same lines, one node apart along x
    while (b < c.size() && compare_lines(p[c[b]], p[c[a]]) == 0 &&
           p[c[b]].x[0] == p[c[b - 1]].x[0] + 1)
      ++b;
    for (std::size_t i = a; i < b;) {
      const Point& q = p[c[i]];
      const unsigned mask = line_mask(grid, q, q.x[0]);
      std::size_t j = i;  // the run [i, j): its columns q.x[0] .. q.x[0] + (j - i) + 2
      if (line_mask(grid, q, q.x[0] + 1) == mask && line_mask(grid, q, q.x[0] + 2) == mask &&
          line_mask(grid, q, q.x[0] + 3) == mask) {
        j = i + 1;
        while (j < b && j - i < SeparableStencil::kMaxRun &&
               line_mask(grid, q, p[c[j]].x[0] + 3) == mask)
          ++j;
      }
      if (j - i >= SeparableStencil::kMinRun) {
        found.push_back({q.z[0] + q.y[0] + q.x[0], i, std::uint32_t(j - i), mask});
        i = j;
      } else {
        ++i;
      }
    }
    a = b;
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const Found& a, const Found& b) { return a.first_node < b.first_node; });
  std::vector<unsigned char> in_run(p.size(), 0);
  for (const Found& f : found) {
    const Point& q = p[c[f.begin]];
    SeparableStencil::Run r{};
    r.count = f.count;
    r.point = std::uint32_t(s.run_index.size());
    r.line_begin = std::uint32_t(s.line_node.size());
    for (int kz = 0; kz < 4; ++kz)
      for (int ky = 0; ky < 4; ++ky)
        if ((f.mask >> (ky + 4 * kz)) & 1u) {
          s.line_node.push_back(q.x[0] + q.y[ky] + q.z[kz]);
          s.line_weight.push_back(q.wy[ky] * q.wz[kz]);
        }
    r.line_end = std::uint32_t(s.line_node.size());
    std::memcpy(r.wx, q.wx, sizeof r.wx);
    for (std::uint32_t i = 0; i < f.count; ++i) {
      s.run_index.push_back(p[c[f.begin + i]].index);
      in_run[c[f.begin + i]] = 1;
    }
    s.runs.push_back(r);
  }
  std::size_t kept = 0;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (!in_run[k]) s.points[kept++] = p[k];
  s.points.resize(kept);
}

}  // namespace

SeparableStencil build_separable_stencil(const Grid& grid, const std::vector<double>& x,
                                         const std::vector<double>& y,
                                         const std::vector<double>& z) {
  SeparableStencil s;
  s.points.resize(x.size());
  const int n[3] = {grid.nx, grid.ny, grid.nz};
  for (std::size_t k = 0; k < x.size(); ++k) {
    const Axis1D a[3] = {axis_weights(x[k], Kernel::peskin4), axis_weights(y[k], Kernel::peskin4),
                         axis_weights(z[k], Kernel::peskin4)};
    SeparableStencil::Point& p = s.points[k];
    p.index = std::uint32_t(k);
    int j[3][4];
    for (int q = 0; q < 4; ++q) {
      j[0][q] = x_node(grid, a[0].first + q);  // -1: another slab's node, never live here
      for (int ax = 1; ax < 3; ++ax)
        j[ax][q] = wrap_or_throw(a[ax].first + q, n[ax], grid.periodic[ax], ax);
    }
    for (int q = 0; q < 4; ++q) {
      p.x[q] = std::uint32_t(std::max(j[0][q], 0));
      p.y[q] = std::uint64_t(grid.pitch()) * std::uint64_t(j[1][q]);
      p.z[q] = std::uint64_t(grid.pitch()) * std::uint64_t(grid.ny) * std::uint64_t(j[2][q]);
      p.wx[q] = a[0].w[q];
      p.wy[q] = a[1].w[q];
      p.wz[q] = a[2].w[q];
    }
    p.row = j[0][0] >= 0 && j[0][1] == j[0][0] + 1 && j[0][2] == j[0][0] + 2 &&
            j[0][3] == j[0][0] + 3;
    p.live = 0;
    for (int kz = 0; kz < 4; ++kz)
      for (int ky = 0; ky < 4; ++ky)
        for (int kx = 0; kx < 4; ++kx) {
          if (j[0][kx] < 0) continue;
          const std::size_t node = grid.index(j[0][kx], j[1][ky], j[2][kz]);
          const bool live = a[0].w[kx] * a[1].w[ky] * a[2].w[kz] != 0.0 &&
                            !(grid.dead && grid.dead[node]);
          if (live) p.live |= std::uint64_t(1) << (kx + 4 * ky + 16 * kz);
        }
  }
  find_runs(grid, s);
  const auto first_node = [](const SeparableStencil::Point& p) { return p.z[0] + p.y[0] + p.x[0]; };
  std::stable_sort(s.points.begin(), s.points.end(),
                   [&](const SeparableStencil::Point& a, const SeparableStencil::Point& b) {
                     return first_node(a) < first_node(b);
                   });
  return s;
}

namespace {

using Packed = double __attribute__((vector_size(32)));
using Lanes = long long __attribute__((vector_size(32)));

using RealLine = lattice::real __attribute__((vector_size(4 * sizeof(lattice::real))));

// The lanes of a line of 4 nodes that count, for each 4 bits of Point::live: all ones or zero.
struct alignas(32) LineMasks {
  long long m[16][4];
};
constexpr LineMasks line_masks() {
  LineMasks t{};
  for (int b = 0; b < 16; ++b)
    for (int q = 0; q < 4; ++q)
      t.m[b][q] = ((b >> q) & 1) ? -1 : 0;
  return t;
}
constexpr LineMasks kLineMasks = line_masks();

// u += w times the values, the lanes that do not count cleared (as bits: a NaN there is cleared
// too). (By reference: a vector type returned by value changes the ABI without AVX.)
void add_masked(Packed& u, const Packed& values, const Packed& w, const Lanes& live) {
  u += (Packed)((Lanes)values & live) * w;
}
// As add_masked for four consecutive values of a field, in double. Loaded as one vector: copied
// into an array and then built from its elements, GCC stored the line to the stack in two
// 16-byte halves and read it back as 32 bytes, a store that cannot be forwarded to the load: on
// AMD Zen 3 the interpolation took 5 ms a step instead of 0.9 (docs/performance.md, part 5 (11)).
void add_line(Packed& u, const lattice::real* v, const Packed& w, const Lanes& live) {
  RealLine r;
  std::memcpy(&r, v, sizeof r);
  add_masked(u, __builtin_convertvector(r, Packed), w, live);
}

// As add_masked for the 4 values v[x[0]], .., v[x[3]] (any nodes along x; built in registers).
void add_nodes(Packed& u, const lattice::real* v, const std::uint32_t (&x)[4], const Packed& w,
               const Lanes& live) {
  add_masked(u, Packed{double(v[x[0]]), double(v[x[1]]), double(v[x[2]]), double(v[x[3]])}, w,
             live);
}

// The cache line after the one at v. The points go in the order of their first node, so that
// the next points' lines lie one node further along x each (a pipe's points at one place in
// their rings, ring after ring): 48 streams, more than the hardware's prefetchers follow (the
// interpolation in the paper's pipe at 2 threads 0.46 -> 0.38 ms a step with this, on AMD Zen
// 5; a line further ahead gained less, docs/performance.md, part 5 (15)).
void prefetch_next_line(const lattice::real* v) {
  __builtin_prefetch(reinterpret_cast<const char*>(v) + 64);
}

// A point's 16 lines (ky, kz) as short vectors along x, the 3 components summed per lane over
// (kz, ky), then the lanes (0 + 1) + (2 + 3). Where its x nodes are a line of 4 (Row:
// Point::row) a line is one load of 4 consecutive values, the next cache line prefetched; else
// (the x nodes wrap round the periodic x, or some are another slab's) the 4 values are loaded
// one by one, at p.x[q] (0 for another slab's node: an address of this slab, its lane not
// live). The lanes of nodes that do not count (bits of Point::live) are cleared before the
// product, not multiplied by 0, so that a dead node's value never enters. The mask of a line is
// read from a table (kLineMasks), the line's cleared value and its product added in one FMA
// (where the target has FMA): about 11 instructions a line of a Row point, where widening the
// bits to lanes and a select took 21 (docs/performance.md, part 5 (13)). No branch on the bits:
// taken node by node, skipping the nodes that do not count, the 468 wrapping points of the
// paper's pipe (2.5 % of its points) made the interpolation 3-6 % slower (part 5 (22)).
template <bool Row>
void interpolate_lines(const SeparableStencil::Point& p, const lattice::real* const f[3],
                       double out[3]) {
  const Packed zero = {0, 0, 0, 0};
  Packed wx;
  std::memcpy(&wx, p.wx, sizeof wx);
  Packed u0 = zero, u1 = zero, u2 = zero;
  for (int kz = 0; kz < 4; ++kz)
    for (int ky = 0; ky < 4; ++ky) {
      Lanes live;
      std::memcpy(&live, kLineMasks.m[(p.live >> (4 * ky + 16 * kz)) & 15u], sizeof live);
      const Packed w = (wx * p.wy[ky]) * p.wz[kz];  // Eq. 18, as build_stencil
      const std::size_t n = p.y[ky] + p.z[kz];
      if constexpr (Row) {
        const std::size_t at = n + p.x[0];
        prefetch_next_line(f[0] + at);
        prefetch_next_line(f[1] + at);
        prefetch_next_line(f[2] + at);
        add_line(u0, f[0] + at, w, live);
        add_line(u1, f[1] + at, w, live);
        add_line(u2, f[2] + at, w, live);
      } else {
        add_nodes(u0, f[0] + n, p.x, w, live);
        add_nodes(u1, f[1] + n, p.x, w, live);
        add_nodes(u2, f[2] + n, p.x, w, live);
      }
    }
  out[0] = (u0[0] + u0[1]) + (u0[2] + u0[3]);
  out[1] = (u1[0] + u1[1]) + (u1[2] + u1[3]);
  out[2] = (u2[0] + u2[1]) + (u2[2] + u2[3]);
}

// A run of points (SeparableStencil::Run): L(x) for its count + 3 columns, 8 columns at a time
// (then 4, then one: each column's sum over the lines in the same order), then each point's
// (w_x0 L_i + w_x1 L_i+1) + (w_x2 L_i+2 + w_x3 L_i+3).
template <int L>
void run_columns(const SeparableStencil& s, const SeparableStencil::Run& r,
                 const lattice::real* const f[3], std::uint32_t x, double* const l[3]) {
  using Sum = typename lattice::Lanes<L>::D;
  using Line = typename lattice::Lanes<L>::R;
  Sum a0{}, a1{}, a2{};
  for (std::uint32_t q = r.line_begin; q < r.line_end; ++q) {
    const std::uint64_t n = s.line_node[q] + x;
    const double w = s.line_weight[q];
    Line v0, v1, v2;
    std::memcpy(&v0, f[0] + n, sizeof v0);
    std::memcpy(&v1, f[1] + n, sizeof v1);
    std::memcpy(&v2, f[2] + n, sizeof v2);
    a0 += w * __builtin_convertvector(v0, Sum);
    a1 += w * __builtin_convertvector(v1, Sum);
    a2 += w * __builtin_convertvector(v2, Sum);
  }
  std::memcpy(l[0] + x, &a0, sizeof a0);
  std::memcpy(l[1] + x, &a1, sizeof a1);
  std::memcpy(l[2] + x, &a2, sizeof a2);
}

void interpolate_run(const SeparableStencil& s, const SeparableStencil::Run& r,
                     const lattice::real* const f[3], Vector3 at_points) {
  double columns[3][SeparableStencil::kMaxRun + 3];
  double* const l[3] = {columns[0], columns[1], columns[2]};
  lattice::in_vectors_8_4_1(r.count + 3, [&](auto lanes, std::uint32_t x) {
    run_columns<decltype(lanes)::value>(s, r, f, x, l);
  });
  const std::uint32_t* index = s.run_index.data() + r.point;
  for (int c = 0; c < 3; ++c)
    for (std::uint32_t i = 0; i < r.count; ++i)
      at_points.c[c][index[i]] = (r.wx[0] * l[c][i] + r.wx[1] * l[c][i + 1]) +
                                 (r.wx[2] * l[c][i + 2] + r.wx[3] * l[c][i + 3]);
}

}  // namespace

void spread_along_x(const SeparableStencil& s, const SeparableStencil::Run& r,
                    ConstVector3 at_points, double* const columns[3]) {
  const std::uint32_t* index = s.run_index.data() + r.point;
  for (int c = 0; c < 3; ++c) {
    double along[SeparableStencil::kMaxRun + 6] = {};  // G_i at 3 + i
    for (std::uint32_t i = 0; i < r.count; ++i)
      along[3 + i] = at_points.c[c][index[i]];
    for (std::uint32_t k = 0; k < r.count + 3; ++k)
      columns[c][k] = (r.wx[0] * along[k + 3] + r.wx[1] * along[k + 2]) +
                      (r.wx[2] * along[k + 1] + r.wx[3] * along[k]);
  }
}

std::vector<RunReach> run_reach(const SeparableStencil& s) {
  std::vector<RunReach> reach;
  for (std::uint32_t r = 0; r < s.runs.size(); ++r) {
    const SeparableStencil::Run& run = s.runs[r];
    for (std::uint32_t l = run.line_begin; l < run.line_end; ++l)
      for (std::uint32_t c = 0; c < run.count + 3; ++c)
        reach.push_back({s.line_node[l] + c, r, l, c});
  }
  std::sort(reach.begin(), reach.end(), [](const RunReach& a, const RunReach& b) {
    return a.node != b.node ? a.node < b.node : a.line < b.line;  // a run's lines are its own
  });
  return reach;
}

void interpolate(const SeparableStencil& s, LatticeVector3 field, Vector3 at_points) {
  const lattice::real* const f[3] = {field.c[0], field.c[1], field.c[2]};
#pragma omp parallel
  {
#pragma omp for schedule(static) nowait
    for (std::size_t k = 0; k < s.runs.size(); ++k)
      interpolate_run(s, s.runs[k], f, at_points);
#pragma omp for schedule(static)
    for (std::size_t k = 0; k < s.points.size(); ++k) {
      const SeparableStencil::Point& p = s.points[k];
      double u[3];
      if (p.row)
        interpolate_lines<true>(p, f, u);
      else
        interpolate_lines<false>(p, f, u);
      for (int c = 0; c < 3; ++c)
        at_points.c[c][p.index] = u[c];
    }
  }
}

void spread(const Stencil& s, ConstVector3 at_points, Vector3 at_nodes) {
#pragma omp parallel for schedule(static)
  for (std::size_t m = 0; m < s.nodes.size(); ++m) {
    // Two partial sums, entries taken in turn (two independent chains of additions), added at
    // the end: a fixed order.
    double g[2][3] = {};
    const std::size_t begin = s.node_begin[m], end = s.node_begin[m + 1];
    std::size_t e = begin;
    for (; e + 2 <= end; e += 2)
      for (int q = 0; q < 2; ++q) {
        const std::size_t k = s.node_point[e + std::size_t(q)];
        const double w = s.node_weight[e + std::size_t(q)];
        g[q][0] += at_points.c[0][k] * w;
        g[q][1] += at_points.c[1][k] * w;
        g[q][2] += at_points.c[2][k] * w;
      }
    if (e < end) {
      const std::size_t k = s.node_point[e];
      const double w = s.node_weight[e];
      g[0][0] += at_points.c[0][k] * w;
      g[0][1] += at_points.c[1][k] * w;
      g[0][2] += at_points.c[2][k] * w;
    }
    for (int c = 0; c < 3; ++c)
      at_nodes.c[c][m] = g[0][c] + g[1][c];
  }
}

}  // namespace ibm
