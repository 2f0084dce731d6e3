#include "fluid/walls.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "lattice/d3q15.hpp"
#include "lattice/lanes.hpp"

namespace fluid {

std::vector<unsigned char> dead_nodes(const Box& box, const geometry::Pipe& pipe, double margin) {
  std::vector<unsigned char> dead(box.size(), 0);
#pragma omp parallel for collapse(2) schedule(dynamic)
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x)  // in a slab: its ghost planes too
        dead[box.index(x, y, z)] =
            geometry::farther_than(pipe, box.slab.global(x), y, z, margin) ? 1 : 0;
  return dead;
}

void ChunkedRows::add_row(const std::uint32_t* col, const double* value, std::size_t m,
                          std::size_t n, std::uint32_t base) {
  // The cyclic offsets of the columns, ascending (a row at the periodic end has its columns
  // beyond the end first: they are the ones before it).
  std::vector<std::pair<std::int32_t, double>> by_offset(m);
  for (std::size_t e = 0; e < m; ++e) {
    std::int64_t d = std::int64_t(col[e]) - std::int64_t(base);
    if (d >= std::int64_t(n + 1) / 2) d -= std::int64_t(n);
    if (d < -std::int64_t(n) / 2) d += std::int64_t(n);
    by_offset[e] = {std::int32_t(d), value[e]};
  }
  std::stable_sort(by_offset.begin(), by_offset.end(),  // a repeated column keeps its order
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::int32_t> first;  // the row's chunks: a first offset and 4 values each
  std::vector<double> values;
  for (std::size_t e = 0; e < m;) {  // a chunk: the offsets first .. first + 3
    const std::int32_t f = by_offset[e].first;
    first.push_back(f);
    for (std::int32_t q = 0; q < 4; ++q) {
      const bool next = e < m && by_offset[e].first == f + q;
      values.push_back(next ? by_offset[e++].second : 0.0);
    }
    reach = std::max({reach, 1 - f, f + 4});
  }
  std::string key(reinterpret_cast<const char*>(first.data()), first.size() * sizeof first[0]);
  key.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof values[0]);
  const auto [at, added] = seen_.emplace(std::move(key), std::uint32_t(pattern_begin.size() - 1));
  if (added) {
    offset.insert(offset.end(), first.begin(), first.end());
    weight.insert(weight.end(), values.begin(), values.end());
    pattern_begin.push_back(offset.size());
  }
  row_base.push_back(base);
  row_pattern.push_back(at->second);
  entries += m;
  chunks += first.size();
}

void extend_cyclic(double* const v[3], std::size_t n, int reach) {
  if (n == 0) return;
  const std::size_t r = std::size_t(reach);
  for (int a = 0; a < 3; ++a) {
    if (r <= n) {  // two block copies
      std::memcpy(v[a] - r, v[a] + n - r, r * sizeof(double));
      std::memcpy(v[a] + n, v[a], r * sizeof(double));
      continue;
    }
    const std::int64_t size = std::int64_t(n);  // a row reaching round more than once
    for (std::int64_t q = 1; q <= reach; ++q) {
      v[a][-q] = v[a][((-q) % size + size) % size];
      v[a][size - 1 + q] = v[a][(q - 1) % size];
    }
  }
}

namespace {

// The table of WallForcing::div_*: the nodes where div G can be non-zero are the reached nodes
// and their live neighbours.
void build_divergence(const Box& box, WallForcing& w) {
  const std::vector<std::size_t>& nodes = w.stencil.nodes;
  constexpr std::size_t none = ~std::size_t{0};
  std::vector<std::size_t> reached(box.size(), none);
  for (std::size_t k = 0; k < nodes.size(); ++k)
    reached[nodes[k]] = k;
  std::vector<unsigned char> near(box.size(), 0);
  for (std::size_t n : nodes) {
    const auto [x, y, z] = box.coordinates(n);
    for (int i = 0; i < lattice::Q; ++i) {
      const std::size_t m = fd_neighbour(box, x, y, z, i).m;
      near[m] = !box.is_dead(m);
    }
  }
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x) {
        const std::size_t n = box.index(x, y, z);
        if (!near[n]) continue;
        w.div_node.push_back(n);
        w.div_begin.push_back(w.div_from.size());
        for (int i = 1; i < lattice::Q; ++i) {
          const Neighbour nb = fd_neighbour(box, x, y, z, i);
          if (reached[nb.m] == none) continue;
          w.div_from.push_back(reached[nb.m]);
          w.div_c.push_back({nb.sign * lattice::cx[i] / 10.0, nb.sign * lattice::cy[i] / 10.0,
                             nb.sign * lattice::cz[i] / 10.0});
        }
      }
  w.div_begin.push_back(w.div_from.size());
}

}  // namespace

namespace {

// The points whose kernel (4 planes, floor(X) - 1 .. floor(X) + 2) reaches this slab, and which
// of them reach another slab too (WallForcing::shared_*).
geometry::WallPoints points_of_slab(const lattice::Slab& slab, const geometry::WallPoints& all,
                                    WallForcing& w) {
  geometry::WallPoints mine = all;
  mine.x.clear();
  mine.y.clear();
  mine.z.clear();
  const int me = slab.owner(slab.first);
  for (std::size_t k = 0; k < all.x.size(); ++k) {
    const int first = int(std::floor(all.x[k])) - 1;
    bool here = false, shared = false;
    for (int q = 0; q < 4; ++q) {
      here = here || slab.owner(first + q) == me;
      shared = shared || slab.owner(first + q) != slab.owner(first);
    }
    if (here && shared) {
      w.shared_local.push_back(mine.x.size());
      w.shared_slot.push_back(w.shared_count);
    }
    if (shared) ++w.shared_count;
    if (!here) continue;
    mine.x.push_back(all.x[k]);
    mine.y.push_back(all.y[k]);
    mine.z.push_back(all.z[k]);
  }
  return mine;
}

// The rows of A (sparse, columns ascending): for point k, every point j that shares a node with
// it, A_kj = sum over the shared nodes of the products of their weights (the stencil's two
// orders).
struct SparseRows {
  std::vector<std::size_t> begin{0};
  std::vector<std::uint32_t> col;
  std::vector<double> value;
};

SparseRows point_operator(const ibm::Stencil& s) {
  SparseRows a;
  std::vector<double> row(s.points, 0.0);
  std::vector<std::uint32_t> touched;
  std::vector<std::size_t> node_of_entry(s.point_node.size());
  {  // the position of each (point, node) entry's node in s.nodes
    std::vector<std::size_t> where;
    std::size_t max_node = 0;
    for (std::size_t n : s.nodes)
      max_node = std::max(max_node, n);
    where.assign(max_node + 1, 0);
    for (std::size_t m = 0; m < s.nodes.size(); ++m)
      where[s.nodes[m]] = m;
    for (std::size_t e = 0; e < s.point_node.size(); ++e)
      node_of_entry[e] = where[s.point_node[e]];
  }
  for (std::size_t k = 0; k < s.points; ++k) {
    touched.clear();
    for (std::size_t e = s.point_begin[k]; e < s.point_begin[k + 1]; ++e) {
      const std::size_t m = node_of_entry[e];
      for (std::size_t f = s.node_begin[m]; f < s.node_begin[m + 1]; ++f) {
        const std::uint32_t j = s.node_point[f];
        if (row[j] == 0.0) touched.push_back(j);
        row[j] += s.point_weight[e] * s.node_weight[f];
      }
    }
    std::sort(touched.begin(), touched.end());
    for (std::uint32_t j : touched) {
      a.col.push_back(j);
      a.value.push_back(row[j]);
      row[j] = 0.0;
    }
    a.begin.push_back(a.col.size());
  }
  return a;
}

// c(a, b) = sum over the integers n of w(n - a) w(n - b), Peskin's 1-D kernel w.
double overlap(double a, double b) {
  double c = 0;
  for (int n = int(std::floor(std::min(a, b))) - 2; n <= int(std::ceil(std::max(a, b))) + 2; ++n)
    c += ibm::peskin4(n - a) * ibm::peskin4(n - b);
  return c;
}

// d taken cyclic in [-n/2, n/2).
std::int64_t cyclic(std::int64_t d, std::int64_t n) {
  d %= n;
  if (d >= (n + 1) / 2) d -= n;
  if (d < -n / 2) d += n;
  return d;
}

// The rings of the wall's points, the runs of points of one x: ring i is points start[i] ..
// start[i + 1] of the returned start (its last entry the number of points).
std::vector<std::size_t> ring_starts(const geometry::WallPoints& p) {
  std::vector<std::size_t> start;
  for (std::size_t k = 0; k < p.x.size(); ++k)
    if (k == 0 || p.x[k] != p.x[k - 1]) start.push_back(k);
  start.push_back(p.x.size());
  return start;
}

// WallForcing::rings from the rows of A (see RingRows). The rings are the runs of points of one
// x; period: the box's length along x.
void build_ring_rows(WallForcing& w, const geometry::WallPoints& p, const SparseRows& a,
                     double period) {
  RingRows& rr = w.rings;
  const std::size_t n = p.x.size();
  const std::vector<std::size_t> start = ring_starts(p);
  const int rings = int(start.size()) - 1;
  auto first_of = [&](int i) { return start[std::size_t(i)]; };
  auto size_of = [&](int i) { return start[std::size_t(i) + 1] - start[std::size_t(i)]; };
  std::vector<int> ring(n);
  for (int i = 0; i < rings; ++i)
    for (std::size_t k = first_of(i); k < first_of(i + 1); ++k)
      ring[k] = i;
  // Each ring's band: the farthest slot (cyclic) of an in-ring entry; -1 where the diagonals
  // would wrap onto one another, or where a point's row holds this slab's nodes only (a shared
  // point of a split box: its H would be a share).
  std::vector<int> band(std::size_t(rings), 0);
  for (std::size_t k = 0; k < n; ++k) {
    const int i = ring[k];
    for (std::size_t e = a.begin[k]; e < a.begin[k + 1]; ++e) {
      if (ring[a.col[e]] != i) continue;
      const std::int64_t d =
          cyclic(std::int64_t(a.col[e]) - std::int64_t(k), std::int64_t(size_of(i)));
      band[std::size_t(i)] = std::max(band[std::size_t(i)], int(std::abs(d)));
    }
  }
  for (int i = 0; i < rings; ++i)
    if (2 * std::size_t(band[std::size_t(i)]) + 1 > size_of(i)) band[std::size_t(i)] = -1;
  for (std::size_t k : w.shared_local)
    band[std::size_t(ring[k])] = -1;
  std::vector<double> exact(n, 0.0), predicted(n, 0.0);
  std::vector<std::uint32_t> touched;
  std::vector<int> near_ring;
  std::vector<RingRows::Term> near;
  std::vector<unsigned char> two_stage(std::size_t(rings), 0), needs_band(std::size_t(rings), 0);
  // The kernels of two points overlap only within 4 along x; 8 rings on each side cover that
  // where the rings are at least 0.5 apart. A ring missed (rings closer than that, as where the
  // wall is steep) leaves entries unmatched: the rows stay rows of A.
  const int window = std::min(8, (rings - 1) / 2);
  for (int i = 0; i < rings; ++i) {
    const std::size_t first = first_of(i), size = size_of(i);
    const double xi = p.x[first];
    near.clear();
    near_ring.clear();
    bool same = band[std::size_t(i)] >= 0;
    for (int d = -window; d <= window && same; ++d) {
      const int i2 = ((i + d) % rings + rings) % rings;
      double dx = p.x[first_of(i2)] - xi;
      dx -= period * std::round(dx / period);
      if (std::abs(dx) >= 4.0) continue;
      const double ratio = overlap(xi, xi + dx) / overlap(xi + dx, xi + dx);
      if (ratio == 0.0) continue;  // no node in both kernels (3 apart on integer x, say)
      same = size_of(i2) == size && band[std::size_t(i2)] >= 0;
      near.push_back({std::uint32_t(first_of(i2)), ratio});
      near_ring.push_back(i2);
    }
    for (std::size_t k = first; k < first + size && same; ++k) {
      touched.clear();
      for (std::size_t e = a.begin[k]; e < a.begin[k + 1]; ++e) {
        touched.push_back(a.col[e]);
        exact[a.col[e]] += a.value[e];
      }
      for (std::size_t t = 0; t < near.size(); ++t) {
        const std::size_t k2 = near[t].first + (k - first);  // k' (Stage 1's row)
        for (std::size_t e = a.begin[k2]; e < a.begin[k2 + 1]; ++e) {
          if (ring[a.col[e]] != near_ring[t]) continue;  // the in-ring block of row k'
          touched.push_back(a.col[e]);
          predicted[a.col[e]] += near[t].ratio * a.value[e];
        }
      }
      double largest = 0, worst = 0;
      for (std::uint32_t j : touched)
        largest = std::max(largest, std::abs(exact[j]));
      for (std::uint32_t j : touched) {
        worst = std::max(worst, std::abs(exact[j] - predicted[j]));
        exact[j] = predicted[j] = 0.0;
      }
      same = worst <= 1e-14 * largest;
    }
    if (!same) continue;
    two_stage[std::size_t(i)] = 1;
    rr.rings.push_back({std::uint32_t(first), std::uint32_t(size), rr.terms.size(),
                        rr.terms.size() + near.size()});
    rr.terms.insert(rr.terms.end(), near.begin(), near.end());
    for (int i2 : near_ring)
      needs_band[std::size_t(i2)] = 1;
  }
  // Stage 1's bands by diagonals, a ring's in-ring block of A; identical ones held once.
  std::unordered_map<std::string, std::size_t> seen;
  std::vector<double> values;
  std::unordered_map<std::size_t, std::uint32_t> h_at;  // by the ring's first point
  std::size_t h_length = 0;
  for (int i = 0; i < rings; ++i) {
    if (!needs_band[std::size_t(i)]) continue;
    const std::size_t first = first_of(i), size = size_of(i);
    const int b = band[std::size_t(i)];
    RingRows::Band placed{std::uint32_t(first), std::uint32_t(size), b, 0, h_length};
    values.assign((2 * std::size_t(b) + 1) * placed.pitch(), 0.0);
    for (std::size_t s = 0; s < size; ++s)
      for (std::size_t e = a.begin[first + s]; e < a.begin[first + s + 1]; ++e) {
        if (ring[a.col[e]] != i) continue;
        const std::int64_t d = cyclic(std::int64_t(a.col[e]) - std::int64_t(first + s),
                                      std::int64_t(size));
        values[std::size_t(d + b) * placed.pitch() + s] = a.value[e];
      }
    std::string key(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
    const auto [at, added] = seen.emplace(std::move(key), rr.diagonal.size());
    if (added) rr.diagonal.insert(rr.diagonal.end(), values.begin(), values.end());
    placed.values = at->second;
    rr.bands.push_back(placed);
    h_at[first] = std::uint32_t(h_length);
    h_length += placed.pitch();
  }
  for (RingRows::Term& t : rr.terms)  // each term's ring's H
    t.first = h_at.at(t.first);
  for (std::size_t k = 0; k < n; ++k) {
    if (two_stage[std::size_t(ring[k])]) continue;
    rr.general.push_back(std::uint32_t(k));
    rr.a_entries += a.begin[k + 1] - a.begin[k];
    rr.a_chunks += w.a.pattern_begin[w.a.row_pattern[k] + 1] - w.a.pattern_begin[w.a.row_pattern[k]];
  }
  for (int c = 0; c < 3; ++c)
    rr.h[c].assign(h_length, 0.0);
}

// The wall's points by ring: each ring's first point (ring_starts) and each point's ring.
struct PointRings {
  std::vector<std::size_t> start, ring;
  explicit PointRings(const geometry::WallPoints& p) : start(ring_starts(p)), ring(p.x.size()) {
    for (std::size_t i = 0; i + 1 < start.size(); ++i)
      for (std::size_t k = start[i]; k < start[i + 1]; ++k)
        ring[k] = i;
  }
  std::size_t count() const { return start.size() - 1; }
  std::size_t size(std::size_t i) const { return start[i + 1] - start[i]; }
  // Point k mapped by r^a f^e (f: place s to -s on k's ring, then r: s to s + n/4, a times).
  std::size_t map(std::size_t k, std::size_t a, int e) const {
    const std::size_t i = ring[k], f = start[i], n = size(i), s = k - f;
    return f + ((e ? (n - s) % n : s) + a * (n / 4)) % n;
  }
};

// Whether row `from` of a matrix by rows (begin, col, value), its columns mapped by `map`, is
// row `to`: each of its entries found at its mapped column in `to`, to `tolerance` (with the
// two rows' entry counts equal, both ways). row: zeros, one a column, left so.
template <class Map>
bool row_maps_onto(const std::size_t* begin, const std::uint32_t* col, const double* value,
                   std::size_t from, std::size_t to, Map&& map, double tolerance,
                   std::vector<double>& row) {
  bool all = true;
  for (std::size_t e = begin[to]; e < begin[to + 1]; ++e)
    row[col[e]] = value[e];
  for (std::size_t e = begin[from]; e < begin[from + 1] && all; ++e)
    all = std::abs(row[map(col[e])] - value[e]) <= tolerance;
  for (std::size_t e = begin[to]; e < begin[to + 1]; ++e)
    row[col[e]] = 0.0;
  return all;
}

// The rings marked in `read`, in ring order, given their groups in gq (2 n values a ring of n
// points: OctetRows): returns each ring's first value (0 for those not read).
std::vector<std::size_t> place_groups(const PointRings& pr, const std::vector<unsigned char>& read,
                                      PointGroups& groups) {
  std::vector<std::size_t> at(pr.count(), 0);
  std::size_t values = 0;
  for (std::size_t i = 0; i < pr.count(); ++i) {
    if (!read[i]) continue;
    at[i] = values;
    groups.rings.push_back({std::uint32_t(pr.start[i]), std::uint32_t(pr.size(i) / 4), values});
    values += 2 * pr.size(i);
  }
  for (int c = 0; c < 3; ++c)
    groups.gq[c].assign(values + 8, 0.0);  // + 8: room to begin at a cache line (line)
  return at;
}

// An octet's entries, the points col[0 .. count) with their weights, by the turn q of their
// point (q = s / m at place s of its ring) into 4 segments, each padded to an even length with a
// zero (2 entries a step): appended to offset (the point's group, at its ring's first value `at`)
// and weight; end[q] is segment q's end.
void add_segments(const PointRings& pr, const std::vector<std::size_t>& at,
                  const std::uint32_t* col, const double* value, std::size_t count,
                  std::vector<std::uint32_t>& offset, std::vector<double>& weight,
                  std::size_t (&end)[4]) {
  for (std::size_t q = 0; q < 4; ++q) {
    const std::size_t segment = offset.size();
    for (std::size_t e = 0; e < count; ++e) {
      const std::size_t i = pr.ring[col[e]], m = pr.size(i) / 4, s = col[e] - pr.start[i];
      if (s / m != q) continue;
      offset.push_back(std::uint32_t(at[i] + 8 * (s % m)));
      weight.push_back(value[e]);
    }
    if ((offset.size() - segment) % 2 != 0) {
      offset.push_back(offset.back());
      weight.push_back(0.0);
    }
    end[q] = offset.size();
  }
}

// WallForcing::octets from the rows of A that RingRows left general (see OctetRows); general then
// keeps the others, and its counts of chunks and entries are taken again.
void build_octet_rows(WallForcing& w, const geometry::WallPoints& p, const SparseRows& a) {
  RingRows& rr = w.rings;
  OctetRows& orows = w.octets;
  const std::size_t n = p.x.size();
  const PointRings pr(p);
  const std::vector<std::size_t>& start = pr.start;
  const std::vector<std::size_t>& ring = pr.ring;
  const std::size_t rings = pr.count();
  auto size_of = [&](std::size_t i) { return pr.size(i); };
  // Point j turned q quarters (r^q), and mirrored (f: s to -s on its ring).
  auto turn = [&](std::size_t j, std::size_t q) { return pr.map(j, q, 0); };
  auto mirror = [&](std::size_t j) { return pr.map(j, 0, 1); };
  std::vector<unsigned char> general(rings, 0), shared(rings, 0), turns(rings, 0),
      mirrors(rings, 0);
  for (std::uint32_t k : rr.general)
    general[ring[k]] = 1;
  for (std::size_t k : w.shared_local)
    shared[ring[k]] = 1;
  std::vector<double> row(n, 0.0);
  // Row `from` mapped by `map` against row `to`, entry by entry (both ways where called both
  // ways, or for every row of a ring), to `tolerance`.
  auto matches = [&](std::size_t from, std::size_t to, auto&& map, double tolerance) {
    return row_maps_onto(a.begin.data(), a.col.data(), a.value.data(), from, to, map, tolerance,
                         row);
  };
  for (std::size_t i = 0; i < rings; ++i) {
    const std::size_t f = start[i], m = size_of(i) / 4;
    bool same = general[i] && !shared[i] && m > 0 && size_of(i) % 4 == 0;
    bool mirrored = same;
    for (std::size_t k = f; k < f + size_of(i) && same; ++k) {
      double largest = 0;
      for (std::size_t e = a.begin[k]; e < a.begin[k + 1]; ++e) {
        largest = std::max(largest, std::abs(a.value[e]));
        same = same && size_of(ring[a.col[e]]) % 4 == 0;
      }
      const double tolerance = 1e-13 * largest;
      if (k < f + m)  // the quarter turns of the first quarter's rows: every row of the ring
        for (std::size_t q = 1; q < 4 && same; ++q) {
          auto turned = [&](std::size_t j) { return turn(j, q); };
          auto back = [&](std::size_t j) { return turn(j, 4 - q); };
          same = matches(k, k + q * m, turned, tolerance) &&
                 matches(k + q * m, k, back, tolerance);
        }
      mirrored = mirrored && same && matches(k, mirror(k), mirror, tolerance);
    }
    turns[i] = same ? 1 : 0;
    mirrors[i] = same && mirrored ? 1 : 0;
  }
  // The rings the octets read, copied into gq in ring order: 8 values a group (OctetRows).
  std::vector<unsigned char> read(rings, 0);
  for (std::size_t i = 0; i < rings; ++i) {
    if (!turns[i]) continue;
    for (std::size_t k = start[i]; k < start[i] + size_of(i) / 4; ++k)
      for (std::size_t e = a.begin[k]; e < a.begin[k + 1]; ++e)
        read[ring[a.col[e]]] = 1;
  }
  const std::vector<std::size_t> at = place_groups(pr, read, orows.groups);
  for (std::size_t i = 0; i < rings; ++i) {
    if (!turns[i]) continue;
    const std::size_t m = size_of(i) / 4;
    // With the mirror, the places 0 .. m/2 (those beyond are the mirrored rows of these), else
    // every place of the quarter, each a half octet.
    const std::size_t last = mirrors[i] ? m / 2 : m - 1;
    for (std::size_t t = 0; t <= last; ++t) {
      const std::size_t k = start[i] + t;
      OctetRows::Octet o{std::uint32_t(start[i]), std::uint32_t(m), std::uint32_t(t),
                         !mirrors[i] || t == 0 || 2 * t == m, orows.offset.size(), {}};
      add_segments(pr, at, &a.col[a.begin[k]], &a.value[a.begin[k]], a.begin[k + 1] - a.begin[k],
                   orows.offset, orows.weight, o.end);
      orows.octets.push_back(o);
    }
  }
  std::vector<std::uint32_t> rest;
  rr.a_chunks = rr.a_entries = 0;
  for (std::uint32_t k : rr.general) {
    if (turns[ring[k]]) continue;
    rest.push_back(k);
    const std::uint32_t pattern = w.a.row_pattern[k];
    rr.a_entries += a.begin[k + 1] - a.begin[k];
    rr.a_chunks += w.a.pattern_begin[pattern + 1] - w.a.pattern_begin[pattern];
  }
  rr.general = std::move(rest);
}

// WallForcing::spread from the stencil's node-ordered weights (their points ascending per node).
void build_spread(WallForcing& w) {
  const ibm::Stencil& s = w.stencil;
  for (std::size_t m = 0; m < s.nodes.size(); ++m) {
    const std::size_t e = s.node_begin[m], count = s.node_begin[m + 1] - e;
    w.spread.add_row(&s.node_point[e], &s.node_weight[e], count, s.points,
                     count > 0 ? s.node_point[e] : 0);
  }
  w.spread.done();
}

// WallForcing::stretches (see NodeStretches) from the separable stencil's runs; returns, per
// node of the stencil, whether a stretch holds it. A node is in a stretch if every point whose
// weight reaches it is in a run: then the runs' lines through it give its whole sum (a run's
// lines are live over all its columns, the stencil's nodes are the live ones with a weight).
std::vector<unsigned char> build_node_stretches(WallForcing& w) {
  const ibm::SeparableStencil& sp = w.separable;
  const ibm::Stencil& st = w.stencil;
  NodeStretches& ns = w.stretches;
  std::vector<unsigned char> in_stretch(st.nodes.size(), 0);
  std::vector<unsigned char> in_run(st.points, 0);
  for (std::uint32_t k : sp.run_index)
    in_run[k] = 1;
  ns.column_begin.clear();
  std::uint32_t columns = 0;
  for (const ibm::SeparableStencil::Run& run : sp.runs) {
    ns.column_begin.push_back(columns);
    columns += run.count + 3;
  }
  for (auto& c : ns.columns)
    c.assign(columns, 0.0);
  const std::vector<ibm::RunReach> reach = ibm::run_reach(sp);
  // Node m's terms: reach[begin[m] .. end[m]); whole[m]: all its points are in runs.
  std::vector<std::size_t> begin(st.nodes.size()), end(st.nodes.size());
  std::vector<unsigned char> whole(st.nodes.size(), 0);
  std::size_t e = 0;
  for (std::size_t m = 0; m < st.nodes.size(); ++m) {
    while (e < reach.size() && reach[e].node < st.nodes[m])
      ++e;
    begin[m] = e;
    while (e < reach.size() && reach[e].node == st.nodes[m])
      ++e;
    end[m] = e;
    bool all = e > begin[m];
    for (std::size_t j = st.node_begin[m]; j < st.node_begin[m + 1]; ++j)
      all = all && in_run[st.node_point[j]];
    whole[m] = all ? 1 : 0;
  }
  // Node m + 1 continues node m's stretch if it is the next node along x and the same lines
  // reach it, one column on.
  auto continues = [&](std::size_t m) {
    if (st.nodes[m + 1] != st.nodes[m] + 1 || end[m + 1] - begin[m + 1] != end[m] - begin[m])
      return false;
    for (std::size_t j = 0; j < end[m] - begin[m]; ++j) {
      const ibm::RunReach& a = reach[begin[m] + j];
      const ibm::RunReach& b = reach[begin[m + 1] + j];
      if (a.line != b.line || b.column != a.column + 1) return false;
    }
    return true;
  };
  ns.stretches.clear();
  ns.terms.clear();
  for (std::size_t m = 0; m < st.nodes.size();) {
    if (!whole[m]) {
      ++m;
      continue;
    }
    std::size_t last = m + 1;
    while (last < st.nodes.size() && whole[last] && continues(last - 1))
      ++last;
    NodeStretches::Stretch t{st.nodes[m], std::uint32_t(m), std::uint32_t(last - m),
                             std::uint32_t(ns.terms.size()), 0};
    for (std::size_t j = begin[m]; j < end[m]; ++j)
      ns.terms.push_back(
          {ns.column_begin[reach[j].run] + reach[j].column, sp.line_weight[reach[j].line]});
    t.term_end = std::uint32_t(ns.terms.size());
    ns.stretches.push_back(t);
    for (std::size_t q = m; q < last; ++q)
      in_stretch[q] = 1;
    m = last;
  }
  return in_stretch;
}

// WallForcing::node_octets (see NodeOctets) from the stencil's node-ordered weights and the
// spread's rows. The section's centre is the first ring's mean point; its quarter turn and
// mirror, maps of the lattice's (y, z) about it, are those that carry that ring's point s to
// s + m and to -s.
void build_node_octets(WallForcing& w, const Box& box, const geometry::WallPoints& p,
                       std::vector<unsigned char> done) {
  NodeOctets& no = w.node_octets;
  const ibm::Stencil& st = w.stencil;
  const std::size_t nodes = st.nodes.size();
  no.sums.assign(3 * nodes, 0.0);
  no.runs.clear();
  for (std::size_t m = 0; m < nodes; ++m) {
    if (done[m]) continue;  // a stretch's
    const std::size_t n = w.stencil.nodes[m];
    if (!no.runs.empty()) {
      NodeOctets::Run& r = no.runs.back();
      if (r.count < NodeOctets::kRun && n == r.n + r.count) {
        ++r.count;
        continue;
      }
    }
    no.runs.push_back({std::uint32_t(m), 1, n});
  }
  auto finish = [&] {  // the nodes left are plain
    for (std::size_t m = 0; m < nodes; ++m) {
      if (done[m]) continue;
      no.plain.push_back(std::uint32_t(m));
      const std::uint32_t pattern = w.spread.row_pattern[m];
      no.plain_chunks += w.spread.pattern_begin[pattern + 1] - w.spread.pattern_begin[pattern];
    }
  };
  const PointRings pr(p);
  const std::vector<std::size_t>& ring = pr.ring;
  const std::size_t rings = pr.count();
  if (rings == 0 || nodes == 0) return finish();
  auto size_of = [&](std::size_t i) { return pr.size(i); };
  // The centre, doubled (ty, tz: integers where the lattice can be symmetric about it), and the
  // maps on coordinates doubled about it (Y = 2 y - ty, Z = 2 z - tz).
  const std::size_t n0 = size_of(0), m0 = n0 / 4;
  double cy = 0, cz = 0;
  for (std::size_t k = 0; k < n0; ++k) {
    cy += p.y[k];
    cz += p.z[k];
  }
  cy /= double(n0);
  cz /= double(n0);
  const double ty = std::round(2 * cy), tz = std::round(2 * cz);
  if (n0 % 4 != 0 || std::abs(2 * cy - ty) > 1e-9 || std::abs(2 * cz - tz) > 1e-9 ||
      (std::int64_t(ty) - std::int64_t(tz)) % 2 != 0)
    return finish();
  using Map = std::array<int, 4>;  // (Y, Z) -> (m[0] Y + m[1] Z, m[2] Y + m[3] Z)
  auto carries = [&](const Map& map, auto&& to) {  // map takes ring 0's point s to point to(s)
    for (std::size_t k = 0; k < n0; ++k) {
      const double y = p.y[k] - cy, z = p.z[k] - cz, j = double(to(k));
      const std::size_t i = std::size_t(j);
      if (std::abs(map[0] * y + map[1] * z - (p.y[i] - cy)) > 1e-9 ||
          std::abs(map[2] * y + map[3] * z - (p.z[i] - cz)) > 1e-9)
        return false;
    }
    return true;
  };
  // The quarter turn anticlockwise (as make_wall_points places them) or clockwise; the mirror
  // in one of the 4 lines of the lattice's symmetry through the centre.
  Map turn{}, mirror{};
  bool turned = false, mirrored = false;
  for (const Map& candidate : {Map{0, -1, 1, 0}, Map{0, 1, -1, 0}})
    if (!turned && carries(candidate, [&](std::size_t k) { return (k + m0) % n0; })) {
      turn = candidate;
      turned = true;
    }
  if (!turned) return finish();
  for (const Map& candidate :
       {Map{1, 0, 0, -1}, Map{-1, 0, 0, 1}, Map{0, 1, 1, 0}, Map{0, -1, -1, 0}})
    if (!mirrored && carries(candidate, [&](std::size_t k) { return (n0 - k) % n0; })) {
      mirror = candidate;
      mirrored = true;
    }
  // Lattice index -> the node's place in the stencil (-1: not reached).
  std::vector<std::int32_t> place(box.size(), -1);
  for (std::size_t m = 0; m < nodes; ++m)
    place[st.nodes[m]] = std::int32_t(m);
  // The place of node m's image by r^a f^e, or -1.
  auto image = [&](std::size_t m, int a, int e) -> std::int64_t {
    const auto [x, y, z] = box.coordinates(st.nodes[m]);
    std::int64_t Y = 2 * std::int64_t(y) - std::int64_t(ty);
    std::int64_t Z = 2 * std::int64_t(z) - std::int64_t(tz);
    auto apply = [&](const Map& map) {
      const std::int64_t y2 = map[0] * Y + map[1] * Z, z2 = map[2] * Y + map[3] * Z;
      Y = y2;
      Z = z2;
    };
    if (e) apply(mirror);
    for (int q = 0; q < a; ++q)
      apply(turn);
    const std::int64_t y2 = (Y + std::int64_t(ty)) / 2, z2 = (Z + std::int64_t(tz)) / 2;
    if (y2 < 0 || z2 < 0 || y2 >= box.ny || z2 >= box.nz) return -1;
    return place[box.index(int(x), int(y2), int(z2))];
  };
  std::vector<double> row(st.points, 0.0);
  // Row `to` against row m mapped by r^a f^e, entry by entry, both ways (the counts equal).
  auto matches = [&](std::size_t m, std::size_t to, int a, int e) {
    double largest = 0;
    bool all = st.node_begin[m + 1] - st.node_begin[m] == st.node_begin[to + 1] - st.node_begin[to];
    for (std::size_t j = st.node_begin[m]; j < st.node_begin[m + 1]; ++j) {
      largest = std::max(largest, std::abs(st.node_weight[j]));
      all = all && size_of(ring[st.node_point[j]]) % 4 == 0;
    }
    auto mapped = [&](std::size_t k) { return pr.map(k, std::size_t(a), e); };
    return all && row_maps_onto(st.node_begin.data(), st.node_point.data(), st.node_weight.data(),
                                m, to, mapped, 1e-13 * largest, row);
  };
  // Node m's lanes, as an octet of 8 (lanes = 8) or half (4): distinct, reached, not taken,
  // their rows m's mapped.
  auto lanes_of = [&](std::size_t m, int lanes, std::uint32_t (&out)[8]) {
    for (int l = 0; l < lanes; ++l) {
      const std::int64_t j = image(m, l % 4, l / 4);
      if (j < 0 || done[std::size_t(j)]) return false;
      for (int k = 0; k < l; ++k)
        if (out[k] == std::uint32_t(j)) return false;
      out[l] = std::uint32_t(j);
      if (!matches(m, std::size_t(j), l % 4, l / 4)) return false;
    }
    return true;
  };
  std::vector<std::size_t> from;  // each octet's node m (lane 0)
  for (std::size_t m = 0; m < nodes; ++m) {
    if (done[m]) continue;
    NodeOctets::Octet o{};
    o.half = !(mirrored && lanes_of(m, 8, o.node));
    if (o.half && !lanes_of(m, 4, o.node)) continue;
    if (o.half) std::fill(o.node + 4, o.node + 8, o.node[0]);  // (not read: lanes 0..3 only)
    for (int l = 0; l < (o.half ? 4 : 8); ++l)
      done[o.node[l]] = 1;
    no.octets.push_back(o);
    from.push_back(m);
  }
  // The rings the octets read, copied into gq in ring order (OctetRows).
  std::vector<unsigned char> read(rings, 0);
  for (std::size_t m : from)
    for (std::size_t j = st.node_begin[m]; j < st.node_begin[m + 1]; ++j)
      read[ring[st.node_point[j]]] = 1;
  const std::vector<std::size_t> at = place_groups(pr, read, no.groups);
  for (std::size_t o = 0; o < no.octets.size(); ++o) {
    NodeOctets::Octet& oc = no.octets[o];
    const std::size_t m = from[o], e = st.node_begin[m];
    oc.begin = no.offset.size();
    add_segments(pr, at, &st.node_point[e], &st.node_weight[e], st.node_begin[m + 1] - e,
                 no.offset, no.weight, oc.end);
  }
  finish();
}

}  // namespace

ibm::Grid ibm_grid(const Box& box) {
  ibm::Grid g;
  g.nx = box.nx;
  g.px = box.px;
  g.ny = box.ny;
  g.nz = box.nz;
  g.periodic[1] = box.y.face == Face::periodic;
  g.periodic[2] = box.z.face == Face::periodic;
  g.slab = box.slab;
  return g;
}

WallForcing make_wall_forcing(const Box& box, const geometry::WallPoints& all_points,
                              int iterations, bool correct_pressure) {
  WallForcing w;
  if (box.slab.split() && correct_pressure) {
    throw std::invalid_argument(
        "the pipe's flux correction is not available in a box split over MPI ranks");
  }
  const geometry::WallPoints points =
      box.slab.split() ? points_of_slab(box.slab, all_points, w) : all_points;
  w.shared_sum.resize(3 * w.shared_count);
  ibm::Grid grid = ibm_grid(box);
  grid.dead = box.dead.empty() ? nullptr : box.dead.data();
  w.stencil = ibm::build_stencil(grid, points.x, points.y, points.z, ibm::Kernel::peskin4);
  w.separable = ibm::build_separable_stencil(grid, points.x, points.y, points.z);
  w.iterations = iterations;
  for (int a = 0; a < 3; ++a) {
    if (correct_pressure) w.g_nodes[a].resize(w.stencil.nodes.size());
    w.u_points[a].resize(w.stencil.points);
    w.a_g[a].resize(w.stencil.points);
  }
  const SparseRows rows = point_operator(w.stencil);
  for (std::size_t k = 0; k < w.stencil.points; ++k)
    w.a.add_row(rows.col.data() + rows.begin[k], rows.value.data() + rows.begin[k],
                rows.begin[k + 1] - rows.begin[k], w.stencil.points, std::uint32_t(k));
  w.a.done();
  build_ring_rows(w, points, rows, box.slab.split() ? double(box.slab.period) : double(box.nx));
  build_octet_rows(w, points, rows);
  build_spread(w);
  build_node_octets(w, box, points, build_node_stretches(w));
  for (int a = 0; a < 3; ++a) {
    w.g_now[a].assign(w.stencil.points + 2 * std::size_t(w.reach()), 0.0);
    w.g_next[a].assign(w.stencil.points + 2 * std::size_t(w.reach()), 0.0);
  }
  w.correct_pressure = correct_pressure;
  if (correct_pressure) build_divergence(box, w);
  return w;
}

#define RBCFLOW_WALL_INLINE __attribute__((always_inline)) inline

namespace {

ibm::Vector3 of(std::vector<double> (&v)[3]) {
  return {{v[0].data(), v[1].data(), v[2].data()}};
}
ibm::LatticeVector3 velocity(const Fields& f) {
  return {{f.ux.data(), f.uy.data(), f.uz.data()}};
}

// The shared points' shares of v summed over the ranks (nothing to do in a whole box).
void sum_shared(WallForcing& w, std::vector<double> (&v)[3]) {
  if (!w.exchange || w.shared_count == 0) return;
  std::fill(w.shared_sum.begin(), w.shared_sum.end(), 0.0);
  for (std::size_t j = 0; j < w.shared_local.size(); ++j)
    for (int a = 0; a < 3; ++a)
      w.shared_sum[3 * w.shared_slot[j] + a] = v[a][w.shared_local[j]];
  w.exchange->sum(w.shared_sum);
  for (std::size_t j = 0; j < w.shared_local.size(); ++j)
    for (int a = 0; a < 3; ++a)
      v[a][w.shared_local[j]] = w.shared_sum[3 * w.shared_slot[j] + a];
}

// u_points = sum of u W over the nodes (Eq. 17).
void interpolate_points(WallForcing& w, const Fields& f) {
  ibm::interpolate(w.separable, velocity(f), of(w.u_points));
  sum_shared(w, w.u_points);
}

using Packed = double __attribute__((vector_size(32)));
// s += w v[j .. j + 3] for one component: a chunk against 4 consecutive values (by reference: a
// vector type returned by value changes the ABI without AVX).
RBCFLOW_WALL_INLINE void add_chunk(Packed& s, const Packed& w, const double* v, std::ptrdiff_t j) {
  Packed x;
  std::memcpy(&x, v + j, sizeof x);
  s += w * x;
}
// A chunk's weights loaded once into a register for the three components' FMAs. GCC 12 folds
// the load into each FMA otherwise: three loads where one does, in loops that the loads bound
// (the general rows of A, all in L1, took 25 % longer). Without AVX the vector is two registers
// and the compiler's choice stands.
RBCFLOW_WALL_INLINE void load_weights(Packed& x, const double* v) {
  std::memcpy(&x, v, sizeof x);
#ifdef __AVX__
  asm("" : "+x"(x));
#endif
}
// The lanes of three vectors summed, each (0 + 1) + (2 + 3): the pairs of a and b in one vector
// (one shuffled add), then its halves; c's pairs in one short vector. About 11 vector operations
// for the three sums, where summing each on its own took 18. (__builtin_shufflevector: GCC 12.)
using Half = double __attribute__((vector_size(16)));
RBCFLOW_WALL_INLINE void lanes(const Packed& a, const Packed& b, const Packed& c, double* out) {
  const Packed ab =
      __builtin_shufflevector(a, b, 0, 4, 2, 6) + __builtin_shufflevector(a, b, 1, 5, 3, 7);
  const Half sum_ab = __builtin_shufflevector(ab, ab, 0, 1) + __builtin_shufflevector(ab, ab, 2, 3);
  const Half cc = __builtin_shufflevector(c, c, 0, 2) + __builtin_shufflevector(c, c, 1, 3);
  out[0] = sum_ab[0];
  out[1] = sum_ab[1];
  out[2] = cc[0] + cc[1];
}

// Row r of m times the vector v (by component) in out[0..2]. Two partial sums per component, the
// chunks taken in turn, then added and their lanes (0 + 1) + (2 + 3): a fixed order, so the same
// bits for any thread count.
RBCFLOW_WALL_INLINE void chunk_row(const ChunkedRows& m, std::size_t r, const double* const v[3],
                                   double* out) {
  const std::int32_t* offset = m.offset.data();
  const double* weight = m.weight.data();
  const std::uint32_t p = m.row_pattern[r];
  const double* const base[3] = {v[0] + m.row_base[r], v[1] + m.row_base[r], v[2] + m.row_base[r]};
  std::size_t c = m.pattern_begin[p];
  const std::size_t end = m.pattern_begin[p + 1];
  const Packed zero = {0, 0, 0, 0};
  Packed s[2][3] = {{zero, zero, zero}, {zero, zero, zero}};
  auto chunk = [&](Packed (&sum)[3], std::size_t at) __attribute__((always_inline)) {
    Packed a;
    load_weights(a, weight + 4 * at);
    for (int d = 0; d < 3; ++d)
      add_chunk(sum[d], a, base[d], offset[at]);
  };
  for (; c + 2 <= end; c += 2) {
    chunk(s[0], c);
    chunk(s[1], c + 1);
  }
  if (c < end) chunk(s[0], c);
  lanes(s[0][0] + s[1][0], s[0][1] + s[1][1], s[0][2] + s[1][2], out);
}

Packed load(const double* v) {
  Packed x;
  std::memcpy(&x, v, sizeof x);
  return x;
}
void store(double* v, const Packed& x) { std::memcpy(v, &x, sizeof x); }

using Octet8 = double __attribute__((vector_size(64)));

// Lanes s + D .. s + D + 7 (|D| <= 8) of a row held in three vectors from s - 8, s and s + 8.
// (Vectors by reference: by value, a build without AVX-512 warns of an ABI change.)
template <int D>
RBCFLOW_WALL_INLINE void shifted(Octet8& out, const Octet8& lo, const Octet8& mid,
                                 const Octet8& hi) {
  static_assert(D >= -8 && D <= 8);
  if constexpr (D >= 0)
    out = __builtin_shufflevector(mid, hi, D, D + 1, D + 2, D + 3, D + 4, D + 5, D + 6, D + 7);
  else
    out = __builtin_shufflevector(lo, mid, 8 + D, 9 + D, 10 + D, 11 + D, 12 + D, 13 + D, 14 + D,
                                  15 + D);
}

// H at points s .. s + 7 of a ring by Band's diagonals from its weights w (B_{-B}'s lanes s on,
// pitch apart) and its G wrapped round (ring[c] + s: G at s; ring[c] from a cache line).
// For a band up to 8 the values of G come from three aligned loads a component, each diagonal's
// shuffled from two of them: the loads at s + d, split across two cache lines for d not a
// multiple of 8, held this loop to about half its speed (section 31). A wider band loads them
// at s + d. Each lane's sum runs over d in ascending order from 0.
template <int B>
RBCFLOW_WALL_INLINE void band_block(const double* w, std::size_t pitch, const double* const ring[3],
                                    std::size_t s, std::ptrdiff_t band, Octet8 (&sum)[3]) {
  auto weights = [&](Octet8 & x, std::ptrdiff_t j) __attribute__((always_inline)) {
    std::memcpy(&x, w + std::size_t(j) * pitch + s, sizeof x);
#ifdef __AVX512F__
    asm("" : "+v"(x));  // one load for the three components' FMAs (as load_weights)
#endif
  };
  auto values = [&](Octet8 & x, int c, std::ptrdiff_t d) __attribute__((always_inline)) {
    std::memcpy(&x, ring[c] + std::ptrdiff_t(s) + d, sizeof x);
  };
  for (int c = 0; c < 3; ++c)
    sum[c] = Octet8{};
  if constexpr (B < 0) {  // any band
    for (std::ptrdiff_t d = -band; d <= band; ++d) {
      Octet8 x, v;
      weights(x, d + band);
      for (int c = 0; c < 3; ++c) {
        values(v, c, d);
        sum[c] += x * v;
      }
    }
  } else {
    Octet8 lo[3], mid[3], hi[3];
    for (int c = 0; c < 3; ++c) {
      values(lo[c], c, -8);
      values(mid[c], c, 0);
      values(hi[c], c, 8);
    }
    [&]<int... J>(std::integer_sequence<int, J...>) __attribute__((always_inline)) {
      (
          [&] __attribute__((always_inline)) {
            constexpr int D = J - B;
            Octet8 x, v;
            weights(x, J);
            for (int c = 0; c < 3; ++c) {
              shifted<D>(v, lo[c], mid[c], hi[c]);
              sum[c] += x * v;
            }
          }(),
          ...);
    }
    (std::make_integer_sequence<int, 2 * B + 1>{});
  }
}

// Stage 1 of RingRows on one ring: H = the ring's in-ring block of A times G, by diagonals, 8
// points at a time. The ring's G is first copied into a buffer of this thread from a cache line,
// its ends wrapped round (G_{s mod size} at s, for s from -pad to pitch + pad), so that every
// block of 8, the ring's ends' too, reads its diagonals' values there (band_block), and stores
// its 8 sums at the ring's H from a cache line (the last block's beyond size into the ring's
// padding), where stage 2 loads them aligned too. Whichever thread, each point's sum runs over d
// in ascending order.
void band_product(const RingRows::Band& r, const double* diagonal, const double* const g[3],
                  double* const h[3]) {
  const std::ptrdiff_t size = r.size, band = r.band;
  const std::size_t pitch = r.pitch();
  const std::ptrdiff_t pad = std::max<std::ptrdiff_t>(8, (band + 7) / 8 * 8);
  const std::size_t length = pitch + 2 * std::size_t(pad) + 8;
  thread_local std::vector<double, LineAligned<double>> buffer;
  if (buffer.size() < 3 * length) buffer.resize(3 * length);  // grows once, not every step
  const double* ring[3];
  for (int c = 0; c < 3; ++c) {
    double* const out = buffer.data() + std::size_t(c) * length + pad;
    const double* const in = g[c] + r.first;
    auto wrapped = [&](std::ptrdiff_t s) {  // G at s mod size (no division: a few a ring)
      std::ptrdiff_t j = s;
      while (j < 0)
        j += size;
      while (j >= size)
        j -= size;
      out[s] = in[j];
    };
    for (std::ptrdiff_t s = -pad; s < 0; ++s)
      wrapped(s);
    std::memcpy(out, in, std::size_t(size) * sizeof(double));
    for (std::ptrdiff_t s = size; s < std::ptrdiff_t(pitch) + pad + 8; ++s)
      wrapped(s);
    ring[c] = out;
  }
  const double* const w = diagonal + r.values;
  auto blocks = [&](auto bc) __attribute__((always_inline)) {  // the band's loop, chosen once
    for (std::size_t s = 0; s < std::size_t(size); s += 8) {
      Octet8 sum[3];
      band_block<decltype(bc)::value>(w, pitch, ring, s, band, sum);
      for (int c = 0; c < 3; ++c)  // the last block's lanes beyond size into the ring's padding
        std::memcpy(h[c] + r.h_at + s, &sum[c], sizeof sum[c]);
    }
  };
  switch (band) {
#define RBCFLOW_BAND(B)                       \
  case B:                                     \
    blocks(std::integral_constant<int, B>{}); \
    break;
    RBCFLOW_BAND(0)
    RBCFLOW_BAND(1)
    RBCFLOW_BAND(2)
    RBCFLOW_BAND(3)
    RBCFLOW_BAND(4)
    RBCFLOW_BAND(5)
    RBCFLOW_BAND(6)
    RBCFLOW_BAND(7)
    RBCFLOW_BAND(8)
#undef RBCFLOW_BAND
    default:
      blocks(std::integral_constant<int, -1>{});
  }
}

// Stage 2 of RingRows on one ring and the update of its points: next = G - (U_0 + A G), A G the
// sum over the ring's terms, in order, of ratio H_{term's ring}; 8 points at a time.
void near_rings(const RingRows::Ring& r, const RingRows::Term* terms, const double* const h[3],
                const double* const g[3], const double* const u[3], double* const next[3]) {
  const std::size_t t0 = r.term_begin, t1 = r.term_end;
  std::size_t s = 0;
  for (; s + 8 <= r.size; s += 8) {
    const Packed zero = {0, 0, 0, 0};
    Packed sum[3][2] = {{zero, zero}, {zero, zero}, {zero, zero}};
    for (std::size_t t = t0; t < t1; ++t) {
      const double ratio = terms[t].ratio;
      const Packed c = {ratio, ratio, ratio, ratio};
      const std::size_t j = terms[t].first + s;
      for (int a = 0; a < 3; ++a) {
        sum[a][0] += c * load(h[a] + j);
        sum[a][1] += c * load(h[a] + j + 4);
      }
    }
    const std::size_t k = r.first + s;
    for (int a = 0; a < 3; ++a) {
      store(next[a] + k, load(g[a] + k) - (load(u[a] + k) + sum[a][0]));
      store(next[a] + k + 4, load(g[a] + k + 4) - (load(u[a] + k + 4) + sum[a][1]));
    }
  }
  for (; s < r.size; ++s) {
    double sum[3] = {0.0, 0.0, 0.0};
    for (std::size_t t = t0; t < t1; ++t)
      for (int a = 0; a < 3; ++a)
        sum[a] += terms[t].ratio * h[a][terms[t].first + s];
    const std::size_t k = r.first + s;
    for (int a = 0; a < 3; ++a)
      next[a][k] = g[a][k] - (u[a][k] + sum[a]);
  }
}

// OctetRows::gq from G on one ring: group t holds G at points t + a m, then at -t + a m (a = 0..3):
// at t = 0 the turned points again, else (m - t) + 3m, (m - t), (m - t) + m, (m - t) + 2m.
void copy_octets(const PointGroups::Ring& r, const double* const g[3], double* const gq[3]) {
  const std::size_t m = r.m;
  for (int c = 0; c < 3; ++c) {
    const double* in = g[c] + r.first;
    double* out = gq[c] + r.at;
    for (std::size_t a = 0; a < 4; ++a)
      out[a] = out[4 + a] = in[a * m];
    for (std::size_t t = 1; t < m; ++t) {
      double* o = out + 8 * t;
      const double* turned = in + t;
      const double* mirrored = in + (m - t);
      o[0] = turned[0];
      o[1] = turned[m];
      o[2] = turned[2 * m];
      o[3] = turned[3 * m];
      o[4] = mirrored[3 * m];
      o[5] = mirrored[0];
      o[6] = mirrored[m];
      o[7] = mirrored[2 * m];
    }
  }
}

// total += the sum v of segment Q of an octet's entries permuted to the octet's lanes: lane a
// (< 4) takes the group's value (a + Q) mod 4, lane 4 + a the value 4 + (a - Q) mod 4
// (OctetRows). (Vectors by reference: by value, a build without AVX-512 warns of an ABI change.)
template <int Q>
RBCFLOW_WALL_INLINE void add_permuted(Octet8& total, const Octet8& v) {
  total += __builtin_shufflevector(v, v, (0 + Q) & 3, (1 + Q) & 3, (2 + Q) & 3, (3 + Q) & 3,
                                   4 + ((0 - Q) & 3), 4 + ((1 - Q) & 3), 4 + ((2 - Q) & 3),
                                   4 + ((3 - Q) & 3));
}

// The sums of an octet's entries (OctetRows, NodeOctets) against G by groups, in its lanes: per
// segment q two partial sums by component, the entries taken in turn, added and permuted, the
// segments added in order q = 0..3: a fixed order, so the same bits for any thread count.
RBCFLOW_WALL_INLINE void octet_sum(std::size_t begin, const std::size_t (&end)[4],
                                   const std::uint32_t* offset, const double* weight,
                                   const double* const gq[3], Octet8 (&total)[3]) {
  auto entry = [&](Octet8 (&sum)[3], std::size_t e) __attribute__((always_inline)) {
    const double we = weight[e];
    const Octet8 w8 = {we, we, we, we, we, we, we, we};  // (set lane by lane, it went by the stack)
    for (int c = 0; c < 3; ++c) {
      Octet8 x;
      std::memcpy(&x, gq[c] + offset[e], sizeof x);
      sum[c] += w8 * x;
    }
  };
  auto segment = [&](auto qc) __attribute__((always_inline)) {
    constexpr int Q = decltype(qc)::value;
    Octet8 s[2][3] = {};
    for (std::size_t e = Q == 0 ? begin : end[Q - 1]; e < end[Q]; e += 2) {  // even
      entry(s[0], e);
      entry(s[1], e + 1);
    }
    for (int c = 0; c < 3; ++c) {
      if constexpr (Q == 0)
        total[c] = s[0][c] + s[1][c];
      else
        add_permuted<Q>(total[c], s[0][c] + s[1][c]);
    }
  };
  segment(std::integral_constant<int, 0>{});
  segment(std::integral_constant<int, 1>{});
  segment(std::integral_constant<int, 2>{});
  segment(std::integral_constant<int, 3>{});
}

// The rows of an octet (OctetRows) and their update next = G - (U_0 + A G).
void octet_product(const OctetRows::Octet& o, const std::uint32_t* offset, const double* weight,
                   const double* const gq[3], const double* const g[3], const double* const u[3],
                   double* const next[3]) {
  Octet8 total[3];
  octet_sum(o.begin, o.end, offset, weight, gq, total);
  const int lanes = o.half ? 4 : 8;
  for (int l = 0; l < lanes; ++l) {
    const std::size_t k = OctetRows::row(o, l);
    for (int c = 0; c < 3; ++c)
      next[c][k] = g[c][k] - (u[c][k] + total[c][l]);
  }
}

// One iteration of Eqs. 21-24 on the points: next = G - (U_0 + A G), A G being the velocity that
// spreading G adds, interpolated back. In a split box a shared point's row of A holds this slab's
// nodes only: its A G (in a_g) is summed over the ranks and its next taken again.
void iterate(WallForcing& w, const double* const g[3], double* const next[3]) {
  auto update = [&](std::size_t k, const double* ag) __attribute__((always_inline)) {
    for (int a = 0; a < 3; ++a)
      next[a][k] = g[a][k] - (w.u_points[a][k] + ag[a]);
  };
  RingRows& rr = w.rings;
  OctetRows& orows = w.octets;
  double* const h[3] = {rr.h[0].data(), rr.h[1].data(), rr.h[2].data()};
  double* const gq[3] = {orows.groups.line(0), orows.groups.line(1), orows.groups.line(2)};
  const double* const u[3] = {w.u_points[0].data(), w.u_points[1].data(), w.u_points[2].data()};
#pragma omp parallel
  {
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < orows.groups.rings.size(); ++i)
      copy_octets(orows.groups.rings[i], g, gq);
#pragma omp for schedule(static)  // its barrier: H and gq complete
    for (std::size_t b = 0; b < rr.bands.size(); ++b)
      band_product(rr.bands[b], rr.diagonal.data(), g, h);  // stage 1
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < rr.rings.size(); ++i)  // stage 2
      near_rings(rr.rings[i], rr.terms.data(), h, g, u, next);
#pragma omp for schedule(static) nowait
    for (std::size_t o = 0; o < orows.octets.size(); ++o)
      octet_product(orows.octets[o], orows.offset.data(), orows.weight.data(), gq, g, u, next);
#pragma omp for schedule(static) nowait  // the region's end is the barrier
    for (std::size_t q = 0; q < rr.general.size(); ++q) {
      const std::size_t k = rr.general[q];
      double r[3];
      chunk_row(w.a, k, g, r);
      update(k, r);
    }
  }
  if (!w.exchange || w.shared_count == 0) return;
  for (std::size_t k : w.shared_local) {
    double r[3];
    chunk_row(w.a, k, g, r);
    for (int a = 0; a < 3; ++a)
      w.a_g[a][k] = r[a];
  }
  sum_shared(w, w.a_g);
  for (std::size_t k : w.shared_local) {
    const double ag[3] = {w.a_g[0][k], w.a_g[1][k], w.a_g[2][k]};
    update(k, ag);
  }
}

// u += G on L nodes of a stretch from node x of it on (NodeStretches), G also into g_nodes where
// kept (keep: not null).
template <int L>
RBCFLOW_WALL_INLINE void stretch_nodes(const NodeStretches& ns, const NodeStretches::Stretch& t,
                                       std::uint32_t x, real* const u[3], double* const keep[3]) {
  using Sum = typename lattice::Lanes<L>::D;
  using Line = typename lattice::Lanes<L>::R;
  Sum a[3] = {};
  for (std::uint32_t q = t.term_begin; q < t.term_end; ++q) {
    const NodeStretches::Term term = ns.terms[q];
    for (int c = 0; c < 3; ++c) {
      Sum v;
      std::memcpy(&v, ns.columns[c].data() + term.column + x, sizeof v);
      a[c] += term.weight * v;
    }
  }
  for (int c = 0; c < 3; ++c) {
    Line v;
    std::memcpy(&v, u[c] + t.n + x, sizeof v);
    v = __builtin_convertvector(__builtin_convertvector(v, Sum) + a[c], Line);
    std::memcpy(u[c] + t.n + x, &v, sizeof v);
    if (keep) std::memcpy(keep[c] + t.m + x, &a[c], sizeof a[c]);
  }
}

void spread_stretch(const NodeStretches& ns, const NodeStretches::Stretch& t, real* const u[3],
                    double* const keep[3]) {
  lattice::in_vectors_8_4_1(t.count, [&](auto lanes, std::uint32_t x) {
    stretch_nodes<decltype(lanes)::value>(ns, t, x, u, keep);
  });
}

// u = u* + G at the reached nodes, G spread from the points' G (Eqs. 21-22; u still holds u*).
// The stretches' nodes (NodeStretches): the runs' G spread along x into their columns, then G
// from the columns straight into u along each stretch. The others: G at the nodes
// (NodeOctets::sums, a node's 3 components side by side: an octet's lanes store in 8 streams,
// not 24) from the node octets' lanes and the plain nodes' rows, then added to u in the nodes'
// order. (Added from the octets' lanes at once, u's lines were taken in 24 streams, 8 nodes
// apart, and the spread was no faster.) With the flux correction G stays at the nodes too
// (g_nodes).
void correct(WallForcing& w, const double* const g[3], Fields& f) {
  real* u[3] = {f.ux.data(), f.uy.data(), f.uz.data()};
  const bool keep = w.correct_pressure;
  NodeOctets& no = w.node_octets;
  double* const gq[3] = {no.groups.line(0), no.groups.line(1), no.groups.line(2)};
  double* const sums = no.sums.data();
  NodeStretches& ns = w.stretches;
  double* const g_nodes[3] = {w.g_nodes[0].data(), w.g_nodes[1].data(), w.g_nodes[2].data()};
#pragma omp parallel
  {
#pragma omp for schedule(static) nowait
    for (std::size_t r = 0; r < w.separable.runs.size(); ++r) {
      double* const columns[3] = {ns.columns[0].data() + ns.column_begin[r],
                                  ns.columns[1].data() + ns.column_begin[r],
                                  ns.columns[2].data() + ns.column_begin[r]};
      ibm::spread_along_x(w.separable, w.separable.runs[r], {{g[0], g[1], g[2]}}, columns);
    }
#pragma omp for schedule(static)  // its barrier: gq and the runs' columns complete
    for (std::size_t i = 0; i < no.groups.rings.size(); ++i)
      copy_octets(no.groups.rings[i], g, gq);
#pragma omp for schedule(static) nowait
    for (std::size_t o = 0; o < no.octets.size(); ++o) {
      const NodeOctets::Octet& oc = no.octets[o];
      Octet8 total[3];
      octet_sum(oc.begin, oc.end, no.offset.data(), no.weight.data(), gq, total);
      const int lanes = oc.half ? 4 : 8;
      for (int l = 0; l < lanes; ++l)
        for (int c = 0; c < 3; ++c)
          sums[3 * std::size_t(oc.node[l]) + std::size_t(c)] = total[c][l];
    }
#pragma omp for schedule(static)  // its barrier: G at every node
    for (std::size_t j = 0; j < no.plain.size(); ++j)
      chunk_row(w.spread, no.plain[j], g, sums + 3 * std::size_t(no.plain[j]));
#pragma omp for schedule(static) nowait
    for (std::size_t r = 0; r < no.runs.size(); ++r) {
      const NodeOctets::Run run = no.runs[r];
      const double* __restrict const s = sums + 3 * std::size_t(run.m);
      real* __restrict const u0 = u[0] + run.n;
      real* __restrict const u1 = u[1] + run.n;
      real* __restrict const u2 = u[2] + run.n;
      for (std::size_t i = 0; i < run.count; ++i) {
        u0[i] = real(u0[i] + s[3 * i]);
        u1[i] = real(u1[i] + s[3 * i + 1]);
        u2[i] = real(u2[i] + s[3 * i + 2]);
      }
      if (keep)
        for (int c = 0; c < 3; ++c)
          for (std::size_t i = 0; i < run.count; ++i)
            w.g_nodes[c][run.m + i] = s[3 * i + std::size_t(c)];
    }
#pragma omp for schedule(static) nowait
    for (std::size_t t = 0; t < ns.stretches.size(); ++t)
      spread_stretch(ns, ns.stretches[t], u, keep ? g_nodes : nullptr);
  }
}

// The flux correction: p -= div G / 6 (the next step's pressure update sees div(u* + G); this
// takes div G back out).
void take_out_divergence(const WallForcing& w, Fields& f) {
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < w.div_node.size(); ++k) {
    double div = 0;
    for (std::size_t j = w.div_begin[k]; j < w.div_begin[k + 1]; ++j) {
      const std::size_t m = w.div_from[j];
      div += w.div_c[j][0] * w.g_nodes[0][m] + w.div_c[j][1] * w.g_nodes[1][m] +
             w.div_c[j][2] * w.g_nodes[2][m];
    }
    f.p[w.div_node[k]] -= real(div / 6.0);
  }
}

}  // namespace

void apply_wall_forcing(WallForcing& w, Fields& f) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  interpolate_points(w, f);  // Eq. 17: U_0 = interpolated u*
  const std::size_t points = w.stencil.points;
  const int reach = w.reach();
  double* g[3] = {w.g_now[0].data() + reach, w.g_now[1].data() + reach, w.g_now[2].data() + reach};
  double* next[3] = {w.g_next[0].data() + reach, w.g_next[1].data() + reach,
                     w.g_next[2].data() + reach};
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < points; ++k)
    for (int a = 0; a < 3; ++a)
      g[a][k] = -w.u_points[a][k];  // Eq. 20, wall velocity 0
  const auto t1 = clock::now();
  for (int l = 0; l < w.iterations; ++l) {
    extend_cyclic(g, points, reach);
    iterate(w, g, next);  // Eqs. 21-24: G_{l+1} = G_l - (U_0 + A G_l)
    std::swap(g, next);
  }
  const auto t2 = clock::now();
  extend_cyclic(g, points, reach);
  correct(w, g, f);  // u = u* + G_L (Eqs. 21-22)
  if (w.correct_pressure) take_out_divergence(w, f);
  const auto seconds = [](clock::time_point a, clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  w.last_times = {seconds(t0, t1), seconds(t1, t2), seconds(t2, clock::now())};
}

WallLoads wall_forcing_loads(const WallForcing& w) {
  WallLoads l;
  for (const ibm::SeparableStencil::Point& p : w.separable.points)
    l.interpolation += p.row ? 64.0 : 3.0 * double(__builtin_popcountll(p.live));
  // A run: per vector of its columns (8, 4 or 1) and live line, the line's node and weight and
  // 3 values; per point its index.
  for (const ibm::SeparableStencil::Run& r : w.separable.runs)
    l.interpolation +=
        lattice::vectors_8_4_1(r.count + 3) * 5.0 * double(r.line_end - r.line_begin) + r.count;
  // The two stages as their loops go. Stage 1 (band_product): the ring's G copied, by component
  // a vector of 8 each 8 points and its wrapped values one by one; then per block of 8 points a
  // weight vector a diagonal and, for a band up to 8, 3 vectors of G by component (4 loads a
  // diagonal beyond). Stage 2, 8 points at a time (the sums in registers) or, at a ring's end,
  // one at a time: per term, its ratio and ring and 6 vectors of H for 8 points (3 values of H
  // for one), and G and U_0 for the update.
  const RingRows& rr = w.rings;
  double stages = 0;
  for (const RingRows::Band& b : rr.bands) {
    const double size = b.size, band = b.band, pitch = double(b.pitch());
    const double pad = std::max(8.0, 8 * std::ceil(band / 8));
    const double copy = 3 * (std::ceil(size / 8) + pad + (pitch + pad + 8 - size));
    const double block = band <= 8 ? 9 + (2 * band + 1) : 4 * (2 * band + 1);
    stages += copy + pitch / 8 * block;
  }
  for (const RingRows::Ring& r : rr.rings) {
    const double size = r.size, terms = double(r.term_end - r.term_begin);
    const double vector = 8 * std::floor(size / 8);
    stages += vector / 8 * (8 * terms + 12) + (size - vector) * (5 * terms + 6);
  }
  // The rows 8 at a time: per entry its offset, weight and G by component; per row G and U_0 by
  // component; and G copied into groups, 6 loads a point of the rings copied (3 components, each
  // point in two groups).
  const OctetRows& orows = w.octets;
  double octets = 5.0 * double(orows.weight.size()) + 6.0 * double(orows.rows());
  for (const PointGroups::Ring& r : orows.groups.rings)
    octets += 6.0 * 4.0 * double(r.m);
  l.iterations = double(w.iterations) *
                 (5.0 * double(rr.a_chunks) + 8.0 * double(rr.general.size()) + stages + octets);
  const NodeOctets& no = w.node_octets;
  l.correction = 5.0 * double(no.plain_chunks) + 5.0 * double(no.plain.size()) +
                 5.0 * double(no.weight.size()) + 6.0 * double(no.nodes());
  for (const PointGroups::Ring& r : no.groups.rings)
    l.correction += 6.0 * 4.0 * double(r.m);
  // The stretches: per run, G gathered (2 a point a component: index, value) and each column
  // from 4 values (by component, in vectors of 4); per vector of a stretch's nodes (8, 4 or 1),
  // 5 a term (its column and weight, 3 components) and u.
  for (const ibm::SeparableStencil::Run& r : w.separable.runs)
    l.correction += 6.0 * r.count + 9.0 * (r.count + 3.0);
  for (const NodeStretches::Stretch& t : w.stretches.stretches)
    l.correction +=
        lattice::vectors_8_4_1(t.count) * (5.0 * double(t.term_end - t.term_begin) + 3.0);
  return l;
}

double wall_slip(WallForcing& w, const Fields& f) {
  interpolate_points(w, f);
  double worst = 0;
  for (std::size_t k = 0; k < w.stencil.points; ++k) {
    worst = std::max(
        worst, std::sqrt(w.u_points[0][k] * w.u_points[0][k] + w.u_points[1][k] * w.u_points[1][k] +
                         w.u_points[2][k] * w.u_points[2][k]));
  }
  return w.exchange ? w.exchange->max(worst) : worst;
}

}  // namespace fluid

#undef RBCFLOW_WALL_INLINE
