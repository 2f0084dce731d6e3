#pragma once
// The stationary pipe wall as an immersed boundary: multi-direct forcing (model.md §4,
// Eqs. 17-24) on the velocity after each fluid step, and the nodes beyond the wall that carry
// no flow (model.md §3).
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <new>
#include <string>
#include <unordered_map>
#include <vector>

#include "fluid/exchange.hpp"
#include "fluid/grid.hpp"
#include "geometry/pipe.hpp"
#include "ibm/kernels.hpp"

namespace fluid {

// Nodes farther than `margin` outside the wall carry no flow: if they did, the pressure drop
// would drive them too and the kernel would average that flow into the wall condition.
inline constexpr double dead_margin = 2.5;
std::vector<unsigned char> dead_nodes(const Box& box, const geometry::Pipe& pipe,
                                      double margin = dead_margin);

// A sparse matrix by rows, in chunks of 4 consecutive columns, rows that are the same up to a
// shift held once. Row r has a base column row_base[r] and the chunks of pattern row_pattern[r]:
// chunks pattern_begin[p] .. pattern_begin[p + 1]; chunk c holds the values of columns
// row_base[r] + offset[c] + q (q = 0..3) in weight[4 c + q], 0 for a column the row does not
// have. A chunk is then one short vector of weights against 4 consecutive values of the vector
// it multiplies. The wall's matrices have runs (about 7 consecutive points on each of a few
// rings; 3.4 entries a chunk for A in the paper's case), and the rows of a straight pipe's rings
// repeat (A: 6 228 patterns for 18 552 rows, 4.6 MB instead of 9.6). Offsets are cyclic (in
// [-n/2, n/2) for n columns), so the rows at the periodic ends repeat the others too: the vector
// multiplied must hold its values at -reach .. n + reach - 1, taken modulo n (extend_cyclic).
struct ChunkedRows {
  std::vector<std::uint32_t> row_base, row_pattern;
  std::vector<std::size_t> pattern_begin{0};
  std::vector<std::int32_t> offset;
  std::vector<double> weight;
  std::size_t entries = 0;  // the nonzero values of all rows
  std::size_t chunks = 0;   // the chunks of all rows (each row's own: the work of a product)
  int reach = 3;            // the farthest column a chunk reads from its base, + 1
  // Appends a row with base column `base` of a matrix of n columns: its m values at the columns
  // col[0] <= col[1] <= ... <= col[m - 1] (a column twice, as a spread's row can have on a tiny
  // periodic grid, becomes two chunks at one offset: the sum is still right).
  void add_row(const std::uint32_t* col, const double* value, std::size_t m, std::size_t n,
               std::uint32_t base);
  // Frees what add_row keeps to find repeated rows.
  void done() { seen_ = {}; }

 private:
  std::unordered_map<std::string, std::uint32_t> seen_;
};

// v[-reach .. -1] and v[n .. n + reach - 1] = v taken modulo n, for each of the 3 components.
void extend_cyclic(double* const v[3], std::size_t n, int reach);

// An allocator whose arrays begin at a cache line (64 bytes), for arrays read in vectors of 8
// doubles from multiples of 8: each such load one line, not two.
template <class T>
struct LineAligned {
  using value_type = T;
  LineAligned() = default;
  template <class U>
  LineAligned(const LineAligned<U>&) {}  // NOLINT(google-explicit-constructor): rebinding
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(64)));
  }
  void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t(64)); }
  template <class U>
  bool operator==(const LineAligned<U>&) const {
    return true;
  }
};

// The rows of A that the stretch of straight pipe around them lets be taken in two stages.
// There each ring i is the same section at its own x_i, and the nodes that carry no flow do not
// change with x. The sum over nodes of A_kj = sum W(x - X_k) W(x - X_j) then splits into one
// along x and one over the section. The section part is the same for every ring, so for k on
// ring i and j on ring i':
//   A_kj = r(i, i') A_{k'j},   r(i, i') = c(x_i, x_i') / c(x_i', x_i'),   c(a, b) = sum_n w(n - a) w(n - b)
// where k' is the point of ring i' at k's place in its ring, w is the 1-D kernel and n runs
// over the integers. Stage 1 takes H = (the in-ring blocks of A) G, ring by ring. Stage 2 takes
// (A G)_k = sum over the rings i' near i of r(i, i') H_k'. Both are loops along a ring, with
// one weight per point and diagonal (stage 1) or one per ring (stage 2): short vectors, where a
// row of A is about 14 chunks with their offsets.
// A ring is taken this way only if every entry of its rows equals r A_{k'j} to 1e-14 of the
// row's largest. That is checked entry by entry when it is built, so it holds wherever it is
// used, constriction or not. The other rows (general): the constriction's and those of rings
// within reach of it (4 along x), rings closer than 0.5 apart, the rings of a shared point in a
// split box and those within reach of them, and any ring of a period too short to tell its
// neighbours from their periodic images. Where the section's quarter turns (and mirror) hold
// they are taken 8 or 4 at a time (OctetRows); the rest stay rows of A.
struct RingRows {
  // Stage 1 on one ring of `size` points from `first`: H_s = sum over d = -band .. band of
  // B_d[s] G_{(s + d) mod size}, B_d[s] = diagonal[values + (d + band) pitch() + s] (the ring's
  // in-ring block of A by diagonals, each from a cache line, 0 beyond size; rings with the same
  // block share them), H_s at h[c][h_at + s] (each ring's from a cache line, pitch() long).
  struct Band {
    std::uint32_t first, size;
    std::int32_t band;
    std::size_t values, h_at;
    std::size_t pitch() const { return (std::size_t(size) + 7) / 8 * 8; }
  };
  // Stage 2 on one ring: (A G)_{first + s} = sum over its terms of ratio H_{term.first + s}.
  struct Term {
    std::uint32_t first;  // the near ring's H (its Band's h_at)
    double ratio;         // r(i, i')
  };
  struct Ring {
    std::uint32_t first, size;
    std::size_t term_begin, term_end;
  };
  std::vector<Band> bands;
  std::vector<double, LineAligned<double>> diagonal;
  std::vector<Ring> rings;
  std::vector<Term> terms;
  std::vector<std::uint32_t> general;  // the rows taken from A (ascending)
  std::size_t a_chunks = 0;            // the chunks of the rows of A still read
  std::size_t a_entries = 0;           // and their entries
  std::vector<double, LineAligned<double>> h[3];  // H by component
  // The rows taken in two stages, and their multiply-adds a component: the bands' weights
  // (stage 1) and every row's terms (stage 2).
  std::size_t rows() const {
    std::size_t n = 0;
    for (const Ring& r : rings)
      n += r.size;
    return n;
  }
  std::size_t products() const {
    std::size_t n = 0;
    for (const Band& b : bands)
      n += (2 * std::size_t(b.band) + 1) * b.size;
    for (const Ring& r : rings)
      n += r.size * (r.term_end - r.term_begin);
    return n;
  }
};

// G by groups (OctetRows, NodeOctets): for each ring copied, group t of its quarter (t = 0 ..
// m - 1, from the ring's first value `at`) holds G at its points t + a m, then at -t + a m
// (a = 0..3), the 8 images of point t by the section's quarter turns and mirror: one cache line
// a component.
struct PointGroups {
  struct Ring {
    std::uint32_t first, m;  // the ring's first point, a quarter of its points
    std::size_t at;
  };
  std::vector<Ring> rings;
  std::vector<double> gq[3];  // by component, from line(c)
  // Component c's first group, at a cache line boundary: a group's 8 values are one line.
  double* line(int c) {
    const auto p = reinterpret_cast<std::uintptr_t>(gq[c].data());
    return gq[c].data() + (64 - p % 64) % 64 / sizeof(double);
  }
};

// The rows of A that the section's symmetries let be taken 8 at a time. A ring of n = 4m points
// (n a multiple of 4, as make_wall_points places them by the spacing; a points_per_ring that is
// not refuses them) is carried into itself by the section's quarter turn r (point s to s + m)
// and by its mirror f (s to -s, mod n): the group D4 of 8 maps, r^a f^e (a = 0..3, e = 0, 1).
// Where the lattice, its walls and its dead nodes are unchanged by them too (a section centred
// between nodes or on one, the same faces in y and z), so is A: A_{sk, sj} = A_kj for each map
// s. The rows s k of a point k at place t of its quarter (0 <= t <= m/2) are an octet, lane
// l = a + 4 e the row r^a f^e k (t + a m, or -t + a m), and the 8 rows are one row's entries
// against G mapped:
//   (A G)_{s_l k} = sum over the entries (j, w) of row k of w G_{s_l j}.
// G is copied, ring by ring, into groups of 8 values, one a place t' of a quarter, at cache
// lines: G at t' + a m' (a = 0..3), then at -t' + a m'. An entry's column j = t' + q m' is
// r^q t', and s_l r^q t' is the group's value (a + q) mod 4 for e = 0, 4 + (a - q) mod 4 for
// e = 1: the group permuted by q. The entries of an octet are kept in 4 segments by q, each
// summed against its groups unpermuted (one 64-byte load a component: one weight and 3 loads
// an entry for 8 rows, where a quad of 4 rows by the quarter turns alone took as many for 4),
// the segment's sum permuted once. At t = 0 and t = m/2 the mirrored rows are the turned ones
// (f k = k, or r^{-1} k): a half octet of 4 rows. A ring whose rows are unchanged by the quarter
// turns but not by the mirror is taken in half octets only. A ring is taken so only if each of
// its rows mapped equals the row of the mapped point entry by entry, both ways, to 1e-13 of the
// row's largest (A's own round-off reaches 1.2e-14 there); its columns' rings must have a
// multiple of 4 points. The constriction's rows are these (the straight rings take two stages,
// RingRows).
struct OctetRows {
  struct Octet {
    std::uint32_t first, m, t;  // its ring's first point, a quarter of the ring, the place t
    bool half;                  // 4 rows (lanes 0..3) only
    std::size_t begin;          // its entries: offset[e] (its column's group in gq), weight[e],
    std::size_t end[4];         // segment q from end[q - 1] (begin) to end[q], each of even
                                // length, the last entry padded with a zero weight
  };
  // The row of lane l (< 4 for a half octet): t + a m, or -t + a m (mod 4m), a = l mod 4.
  static std::size_t row(const Octet& o, int l) {
    const std::size_t m = o.m, n = 4 * m, a = std::size_t(l % 4);
    return o.first + (l < 4 ? o.t + a * m : (n - o.t + a * m) % n);
  }
  std::vector<Octet> octets;
  std::vector<std::uint32_t> offset;
  std::vector<double> weight;
  PointGroups groups;  // G by groups, of the rings the entries read
  std::size_t rows() const {
    std::size_t n = 0;
    for (const Octet& o : octets)
      n += o.half ? 4 : 8;
    return n;
  }
  // The multiply-adds a component of the rows' own entries (not the padding's zeros, nor a half
  // octet's other 4 lanes).
  std::size_t products() const {
    std::size_t n = 0;
    for (const Octet& o : octets)
      for (std::size_t e = o.begin; e < o.end[3]; ++e)
        n += weight[e] != 0.0 ? (o.half ? 4 : 8) : 0;
    return n;
  }
};

// The spread of G (Eq. 21) onto the reached nodes that no stretch holds (NodeStretches, below:
// those only a straight stretch's rings reach) 8 nodes at a time, by the same symmetries as
// OctetRows: where the lattice and the wall's points are unchanged by the section's quarter turn
// r and mirror f (of the points: s to s + m, s to -s), node x's 8 images s x (lane a + 4 e:
// r^a f^e x, x's plane) take W(s x - X_{s k}) = W(x - X_k), so that their rows of the spread
// are x's entries (k, w) against G mapped, G by groups as OctetRows holds it (the points' rings
// copied whole). Half octets (lanes 0..3: the 4 turns) where the mirror images are the turned
// ones (a node on a mirror line) or the mirror does not hold. The rows are taken so only if each
// image's row equals x's row mapped, entry by entry, both ways, to 1e-13 of its largest; the
// other nodes (plain) stay rows of WallForcing::spread.
struct NodeOctets {
  struct Octet {
    std::uint32_t node[8];  // lane l's node (its place in the stencil's nodes)
    bool half;              // lanes 0..3 only
    std::size_t begin, end[4];  // the entries by segment, as OctetRows::Octet
  };
  std::vector<Octet> octets;
  std::vector<std::uint32_t> offset;
  std::vector<double> weight;
  PointGroups groups;  // G by groups, of the rings the entries read
  std::vector<std::uint32_t> plain;  // the nodes spread one by one
  std::size_t plain_chunks = 0;      // their rows' chunks in WallForcing::spread
  std::vector<double> sums;          // G at node m at 3 m, by component
  // The reached nodes not in a stretch (NodeStretches) in runs of consecutive indices (nodes m ..
  // m + count - 1 at n .. n + count - 1; a pipe's along x), of at most kRun nodes, so that u + G
  // goes in vectors and the threads share the runs evenly.
  struct Run {
    std::uint32_t m, count;
    std::size_t n;
  };
  static constexpr std::uint32_t kRun = 64;
  std::vector<Run> runs;
  std::size_t nodes() const {
    std::size_t n = 0;
    for (const Octet& o : octets)
      n += o.half ? 4 : 8;
    return n;
  }
};

// The spread (Eq. 21) onto the nodes that only runs of points reach (ibm::SeparableStencil::Run,
// a straight stretch of pipe), factored as the runs' interpolation is: each run's G spread along
// x once, C_r(c) = sum_kx w_x[kx] G_{r, c - kx} for its count + 3 columns c, then at a node
// G = sum over the runs' lines through it of w_y w_z C_r(its column), the lines' terms in the
// order of their runs and lines. Nodes consecutive along x that the same lines reach form a
// stretch, taken in vectors along x into u (and g_nodes); the other nodes are NodeOctets'.
struct NodeStretches {
  struct Stretch {
    std::size_t n;        // its first node in the lattice
    std::uint32_t m;      // and its place in the stencil's nodes
    std::uint32_t count;  // nodes along x
    std::uint32_t term_begin, term_end;
  };
  struct Term {
    std::uint32_t column;  // in columns[c], of the stretch's first node
    double weight;         // the line's w_y w_z
  };
  std::vector<Stretch> stretches;
  std::vector<Term> terms;
  std::vector<std::uint32_t> column_begin;  // run r's columns from column_begin[r]
  std::vector<double> columns[3];           // C_r by component, reused each step
  std::size_t nodes() const {               // in all stretches
    std::size_t n = 0;
    for (const Stretch& t : stretches)
      n += t.count;
    return n;
  }
};

// The lattice as the IBM's kernels see it (the wall's and the cells'): its sizes and row pitch, x
// periodic, y and z periodic as the box, its slab; no dead nodes (the wall sets them).
ibm::Grid ibm_grid(const Box& box);

struct WallForcing {
  ibm::Stencil stencil;  // Peskin weights of every wall point, computed once (the wall is fixed)
  ibm::SeparableStencil separable;  // the same weights for the interpolations (less to read)
  int iterations = 6;    // the paper's L
  // The interpolation of a spread force, point to point: (A G)_k = sum_j A_kj G_j with
  // A_kj = sum over nodes x of W(x - X_k) W(x - X_j) (live nodes, this slab's in a split box),
  // row k of `a`. Eq. 23 after Eqs. 21-22 is U_l = U_0 + A G_l, so the iterations need no lattice
  // node (computed once: the wall is fixed).
  ChunkedRows a;  // base column of row k: k
  // The spread (Eq. 21): row m holds W(x_m - X_k) for the points k that reach the node
  // x_m = stencil.nodes[m] (the stencil's node-ordered weights; base column the first point).
  ChunkedRows spread;
  RingRows rings;  // the rows of A taken in two stages (the others: OctetRows, or read from `a`)
  OctetRows octets;  // the rows of A taken 8 at a time (RingRows::general holds the rest)
  NodeStretches stretches;  // the spread along x where only runs of points reach
  NodeOctets node_octets;  // the spread 8 nodes at a time (and the nodes it leaves to `spread`)
  // Work arrays: the force spread onto the reached nodes (kept for the flux correction only),
  // the interpolated velocity at the points, A G at the shared points of a split box.
  std::vector<double> g_nodes[3], u_points[3], a_g[3];
  // G_l and G_{l+1} of the iterations by component, from reach() values before the first point
  // to reach() after the last (ChunkedRows).
  std::vector<double> g_now[3], g_next[3];
  int reach() const { return std::max(a.reach, spread.reach); }
  // Optional flux correction (off in the paper's method): p -= div G / 6 after the forcing, with
  // div G by Eq. 15 (G odd across box walls and at dead nodes, as fd_neighbour) at every node it
  // reaches: div_node[k] gets the sum over j in [div_begin[k], div_begin[k + 1]) of
  // div_c[j] . G(stencil.nodes[div_from[j]]).
  bool correct_pressure = false;
  std::vector<std::size_t> div_node, div_begin, div_from;
  std::vector<std::array<double, 3>> div_c;
  // A slab of a split box holds the points whose kernel reaches its planes. Those that reach
  // two slabs ("shared", numbered in the order of the wall's points, the same on every rank)
  // get their interpolated velocity summed over the ranks: shared_local[j] is the point here of
  // slot shared_slot[j] among shared_count.
  Exchange* exchange = nullptr;
  std::vector<std::size_t> shared_local, shared_slot;
  std::size_t shared_count = 0;
  std::vector<double> shared_sum;  // 3 shared_count, reused
  // The seconds the last apply_wall_forcing spent in its three parts (rbcflow bench): the
  // interpolation of u* (Eq. 17, with G_0), the L products with A, the spread and correction
  // (with the flux correction when on).
  struct Times {
    double interpolation = 0, iterations = 0, correction = 0;
  } last_times;
};

// Throws std::invalid_argument if a point's kernel leaves the box on a non-periodic side, or if
// correct_pressure is asked of a split box. correct_pressure: see WallForcing (use with
// FluidParams::exact_pressure_moment). Set exchange afterwards for a split box.
WallForcing make_wall_forcing(const Box& box, const geometry::WallPoints& points, int iterations,
                              bool correct_pressure = false);

// u = u* + G with G from the multi-direct forcing iterations of Eqs. 20-24, done on the points:
// U_0 = the interpolation of u* (Eq. 17), G_0 = -U_0 (Eq. 20), G_{l+1} = G_l - (U_0 + A G_l)
// (Eqs. 21-24, the velocity after spreading G_l interpolated), then G_L spread and added to u
// (Eq. 22). The lattice is read once and written once, at the reached nodes. The paper's method
// leaves p alone (Suzuki & Inamuro 2011); then the scheme's continuity holds for u* and the flux
// of u through a constriction's sections varies by the wall force's share (about 8 %, see
// docs/validation.md). With correct_pressure, p -= div G / 6 removes the divergence that G adds.
void apply_wall_forcing(WallForcing& w, Fields& f);

// The loads (instructions, of 4 to 64 bytes) that apply_wall_forcing issues per step for its data,
// not counting loop bookkeeping, by part: for the interpolation 64 a point by lines of 4 nodes
// (3 components and the line's mask, 16 lines), 3 a counted node for the other points, and for
// a run of points 5 a live line each 8 of its columns (node, weight, 3 components) and 1 a point;
// per iteration, 5 a chunk of A (offset, weights, G by component) and 8 a row (its base and
// pattern, the update) for the rows of A still read, the two stages of RingRows as their loops
// issue them (walls.cpp), and for OctetRows 5 an entry, 6 a row (G and U_0 of its 8 or 4 rows)
// and 6 a point of the rings copied into its groups; and for the spread and correction, 5 a chunk
// and 5 a node (base, pattern, u) of the plain nodes, 5 an entry and 6 a node (u and the update)
// of the node octets, 6 a point of their rings copied, and for the stretches 6 a point and 9 a
// column of each run (G gathered, the columns from 4 vectors) and 5 a term and 3 (u) each vector
// of a stretch's nodes (a build without AVX splits each 32-byte load in two: the count is then
// low). rbcflow bench takes this count at the rate of loads from L1 as the bound of each part.
struct WallLoads {
  double interpolation = 0, iterations = 0, correction = 0;
  double total() const { return interpolation + iterations + correction; }
};
WallLoads wall_forcing_loads(const WallForcing& w);

// Largest |u| interpolated at a wall point (Eq. 17); over all ranks in a split box.
double wall_slip(WallForcing& w, const Fields& f);

}  // namespace fluid
