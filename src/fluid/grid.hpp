#pragma once
// The lattice box, its neighbour tables and the macroscopic fields (structure of arrays).
#include <array>
#include <cstddef>
#include <cstdint>
#include <new>
#include <utility>
#include <vector>

#include "lattice/d3q15.hpp"
#include "lattice/real.hpp"
#include "lattice/slab.hpp"

namespace fluid {

enum class Face { wall, periodic };

// Neighbours along one axis. For a wall axis the box face lies half-way between the last node
// and its ghost (half-way bounce-back); a finite difference reaching the ghost reads the mirror
// node (model.md §3), and a population streaming in from the ghost is bounced back.
struct Axis {
  int n = 1;
  Face face = Face::periodic;
  std::vector<int> minus, plus;                    // neighbour at j-1, j+1 (mirrored or wrapped)
  std::vector<double> minus_sign, plus_sign;       // -1 where the neighbour is a mirror (u is odd)
  std::vector<unsigned char> minus_out, plus_out;  // 1 where j-1 (j+1) lies beyond a wall

  Axis() = default;
  Axis(int n_nodes, Face f);
  int neighbour(int j, int d) const { return d == 0 ? j : (d < 0 ? minus[j] : plus[j]); }
  double sign(int j, int d) const { return d == 0 ? 1.0 : (d < 0 ? minus_sign[j] : plus_sign[j]); }
  bool outside(int j, int d) const { return d != 0 && (d < 0 ? minus_out[j] : plus_out[j]); }
};

// One row of the box along x: runs [begin, end) of nodes whose 14 neighbours all carry flow (the
// branch-free bulk of every pass), the live nodes next to a dead one (handled node by node), and
// the dead nodes (skipped: they keep u = 0).
struct Row {
  std::vector<std::pair<int, int>> runs;
  std::vector<int> edge, dead;
  // The edge nodes again, for the fast kernel: in runs [begin, end) of one pattern of dead
  // neighbours (bit i: the neighbour along c_i carries no flow, as fd_neighbour finds it), which
  // a pass takes in one vectorised loop like the bulk (along a pipe's axis whole rows are edge
  // nodes); those at x = 0 and nx - 1 of a box that is not split, whose neighbours wrap, as runs
  // of one node (edge_wrap).
  struct EdgeRun {
    int begin, end;
    std::uint16_t dead;
  };
  std::vector<EdgeRun> edge_runs, edge_wrap;
  // The edge nodes of runs shorter than kWindow (where a constriction's wall crosses the rows,
  // most are runs of 1 or 2 nodes, each of another pattern), not in edge_runs: in windows of
  // kWindow consecutive nodes, which the fast kernel takes as one vector, lane by lane with the
  // lane's own pattern of dead neighbours. A lane whose pattern has bit 0 (kNotInWindow) is not
  // computed there: a dead node, a bulk node, or another window's or run's. A window lies in
  // [1, nx - 1) and in the owned planes, so that its lanes' neighbours along x are in its row;
  // where no window fits (nx < kWindow + 2), the short runs stay in edge_runs.
  static constexpr int kWindow = 8;
  static constexpr std::uint16_t kNotInWindow = 1;
  struct Window {
    int x;  // the first lane's
    std::uint16_t dead[kWindow];
  };
  std::vector<Window> windows;
  bool all_dead() const { return runs.empty() && edge.empty(); }  // no node of it carries flow
};

// The row pitch of the fields: nx rounded up to a cache line of values (8 doubles, 16 floats), so
// that every row of every field begins on a cache line boundary. With rows of 105 doubles (the
// paper's box) most vector loads and stores of a node's own fields straddled two lines, and the
// fluid step took 14 % longer than at 104; padded to 112, 5 % less (docs/performance.md, part 5
// (17)).
inline constexpr int kRowAlign = int(64 / sizeof(lattice::real));
constexpr int row_pitch(int nx) {
  return (nx + kRowAlign - 1) / kRowAlign * kRowAlign;
}

// The whole box, or one slab of it along x (lattice::Slab): then nx counts the owned planes and
// a ghost plane on each side, which the passes read but do not compute (the neighbouring slabs
// fill them, fluid::Exchange), and x wraps nowhere. Indices are local; slab maps x to global.
// A field holds size() values: rows of px = row_pitch(nx), the nodes x < nx of each followed by
// padding that is no node (never a neighbour, never computed, zero unless a loop over all of
// size() writes it); nodes() counts the nodes. Outputs and checkpoints hold the nodes alone, in
// the order (x, y, z) (nodes_of, set_nodes).
struct Box {
  int nx = 1, ny = 1, nz = 1;
  int px = kRowAlign;               // the row pitch: row_pitch(nx)
  Axis y, z;                        // x is always periodic (with the pressure jump)
  std::vector<unsigned char> dead;  // empty, or 1 for nodes that carry no flow (model.md §3)
  std::vector<Row> rows;            // per (y, z), index y + ny z: the owned nodes only
  lattice::Slab slab;               // not split: the whole box

  Box() = default;
  Box(int nx_, int ny_, int nz_, Face fy, Face fz);
  Box(const lattice::Slab& s, int ny_, int nz_, Face fy, Face fz);
  // The owned planes [x_begin(), x_end()) (all of them when the box is not split).
  int x_begin() const { return slab.halo; }
  int x_end() const { return nx - slab.halo; }
  int nx_global() const { return slab.split() ? slab.period : nx; }
  // Marks nodes that carry no flow and rebuilds the rows.
  void set_dead(std::vector<unsigned char> mask);
  bool is_dead(std::size_t n) const { return !dead.empty() && dead[n]; }
  const Row& row(int yy, int zz) const { return rows[std::size_t(yy) + std::size_t(ny) * zz]; }
  std::size_t live_nodes() const;  // owned nodes that carry flow
  std::size_t size() const { return std::size_t(px) * ny * nz; }  // values a field holds
  std::size_t nodes() const { return std::size_t(nx) * ny * nz; }
  std::size_t index(int x, int yy, int zz) const {
    return std::size_t(x) + std::size_t(px) * (std::size_t(yy) + std::size_t(ny) * zz);
  }
  // The (x, y, z) of index n.
  std::array<int, 3> coordinates(std::size_t n) const {
    return {int(n % std::size_t(px)), int(n / std::size_t(px) % std::size_t(ny)),
            int(n / std::size_t(px) / std::size_t(ny))};
  }
  int wrap_x(int x) const { return x < 0 ? x + nx : (x >= nx ? x - nx : x); }
  // The local x of the owned node at global x (any integer: x is periodic), -1 if not owned.
  int owned_x(int gx) const {
    return slab.split() ? slab.local(gx) : ((gx % nx) + nx) % nx;
  }
};

// A field's values at the nodes, in the order (x, y, z) (without the rows' padding), and back.
template <class F>
std::vector<double> nodes_of(const Box& b, const F& f) {
  std::vector<double> v;
  v.reserve(b.nodes());
  for (int z = 0; z < b.nz; ++z)
    for (int y = 0; y < b.ny; ++y)
      for (int x = 0; x < b.nx; ++x)
        v.push_back(double(f[b.index(x, y, z)]));
  return v;
}
template <class F>
void set_nodes(const Box& b, const std::vector<double>& v, F& f) {
  std::size_t k = 0;
  for (int z = 0; z < b.nz; ++z)
    for (int y = 0; y < b.ny; ++y)
      for (int x = 0; x < b.nx; ++x)
        f[b.index(x, y, z)] = lattice::real(v[k++]);
}

// The neighbour of (x, y, z) along c_i for a finite difference, and the sign u takes there:
// beyond a box wall the mirror node, at a dead node this node itself, with u odd (no slip) and
// phi, p and mu S even (model.md §3).
struct Neighbour {
  std::size_t m;
  double sign;
};

inline Neighbour fd_neighbour(const Box& box, int x, int y, int z, int i) {
  const std::size_t m =
      box.index(box.wrap_x(x + lattice::cx[i]), box.y.neighbour(y, lattice::cy[i]),
                box.z.neighbour(z, lattice::cz[i]));
  if (box.is_dead(m)) return {box.index(x, y, z), -1.0};
  return {m, box.y.sign(y, lattice::cy[i]) * box.z.sign(z, lattice::cz[i])};
}

// The memory of one field (StaggeredAllocator): 64-byte aligned, at another offset within a page
// for each allocation (5 cache lines further than the last). The kernels read 10-20 fields at
// the same index in one loop; fields that all start at the same page offset (as large
// allocations do) fall into the same set of the L1 cache and evict each other (measured: the
// collide pass 2x slower at 64^3, docs/performance.md). A field of at least 2 MiB begins within
// the first 4 KiB of a 2 MiB boundary and is advised to the kernel as transparent huge pages:
// with 4 KiB pages the 18-23 streams of a pass each crossed a page every 512 nodes, where the
// hardware prefetcher stops and a TLB miss begins (the fluid step about 10 % slower, part 5 (12)).
void* allocate_field(std::size_t bytes);
void deallocate_field(void* p, std::size_t bytes) noexcept;
// Whether a field of this many bytes is advised as huge pages.
bool field_in_huge_pages(std::size_t bytes);

template <class T>
struct StaggeredAllocator {
  using value_type = T;
  StaggeredAllocator() = default;
  template <class U>
  StaggeredAllocator(const StaggeredAllocator<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(allocate_field(n * sizeof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { deallocate_field(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const StaggeredAllocator<U>&) const {
    return true;
  }
};
using lattice::real;  // double, or float with -DRBCFLOW_SINGLE=ON
using Field = std::vector<real, StaggeredAllocator<real>>;

// Fields at a fixed distance from one another: field j of a block begins j * stride() elements
// after field 0. A pass that reads several of them at the same neighbours then needs one address
// per neighbour, the fields at constant offsets from it (docs/performance.md, part 5 (13): the
// viscous pass, which read 7 fields at 14 neighbours through 98 addresses reloaded from the
// stack, issues 28 % fewer instructions so). The stride is kBlockStride, known at compile
// time, for fields of up to kBlockStride - 5 cache lines elements (about 2^25 in double: 33.5
// million nodes a rank); a larger one gets a stride of its own, and the passes read it as
// separate fields. The memory is reserved, not committed, beyond each field's end (one mapping
// of about 1.5 GiB of address space for 7 fields, MAP_NORESERVE, which a kernel in strict
// overcommit counts in full; where the mapping is refused, as under ulimit -v, or off Linux,
// the fields packed at a stride of their own instead; a field of 2 MiB or more is advised as
// huge pages, as allocate_field does). At kBlockStride consecutive fields are 5 cache lines
// apart within a page, as StaggeredAllocator's, at the page offsets that as many separate
// fields would get. Zero-initialised; copies are deep.
inline constexpr std::ptrdiff_t kBlockStride =
    std::ptrdiff_t(((std::size_t(1) << 28) + (std::size_t(1) << 21) + 5 * 64) / sizeof(real));
class FieldBlock {
 public:
  FieldBlock() = default;
  // count fields of n elements; stride 0: kBlockStride where n fits, else n's own.
  FieldBlock(int count, std::size_t n, std::ptrdiff_t stride = 0);
  FieldBlock(const FieldBlock& o);
  FieldBlock(FieldBlock&& o) noexcept;
  FieldBlock& operator=(const FieldBlock& o);
  FieldBlock& operator=(FieldBlock&& o) noexcept;
  ~FieldBlock();
  real* field(int j) { return base_ + j * stride_; }
  const real* field(int j) const { return base_ + j * stride_; }
  int count() const { return count_; }
  std::size_t size() const { return n_; }
  std::ptrdiff_t stride() const { return stride_; }

 private:
  void release() noexcept;
  real* base_ = nullptr;
  void* map_ = nullptr;  // the mapping (or allocation) that holds the fields
  std::size_t map_bytes_ = 0, n_ = 0;
  std::ptrdiff_t stride_ = 0;
  int count_ = 0;
};

// One field of a FieldBlock, read and written as a Field is (data, size, [], iteration, ==).
class FieldRef {
 public:
  FieldRef() = default;
  FieldRef(real* p, std::size_t n) : p_(p), n_(n) {}
  real* data() { return p_; }
  const real* data() const { return p_; }
  std::size_t size() const { return n_; }
  real& operator[](std::size_t i) { return p_[i]; }
  const real& operator[](std::size_t i) const { return p_[i]; }
  real* begin() { return p_; }
  real* end() { return p_ + n_; }
  const real* begin() const { return p_; }
  const real* end() const { return p_ + n_; }
  bool operator==(const FieldRef& o) const;

 private:
  real* p_ = nullptr;
  std::size_t n_ = 0;
};

// The state of the fluid: order parameter, pressure, velocity.
struct Fields {
  Field phi, p, ux, uy, uz;
  Fields() = default;
  explicit Fields(std::size_t n) : phi(n), p(n), ux(n), uy(n), uz(n) {}
};

// Per-node quantities derived from the fields each step (Eqs. 13-16).
struct Derived {
  Field chem;        // p0(phi) - kappa phi lap(phi) - kappa/6 |grad phi|^2
  Field gx, gy, gz;  // grad phi (Eq. 15)
  // mu and S, what the viscous force reads, in one block: fields kMu, kSxx, ... of `viscous_in`.
  enum : int { kMu, kSxx, kSyy, kSzz, kSxy, kSxz, kSyz, kViscousIn };
  FieldBlock viscous_in;
  FieldRef mu;                              // viscosity from phi
  FieldRef sxx, syy, szz, sxy, sxz, syz;  // S = grad u + grad u^T (Eq. 15)
  Field vx, vy, vz;                       // V = div(mu S)
  // The fast kernel writes the entries at the dead nodes once: they depend on phi there alone,
  // which no pass changes (dead nodes keep their state), and no live node reads them.
  bool dead_derivatives = false, dead_viscous = false;
  Derived() = default;
  // block_stride: FieldBlock's (0: kBlockStride where the box fits).
  explicit Derived(std::size_t n, std::ptrdiff_t block_stride = 0);
  Derived(const Derived& o);
  Derived(Derived&& o) noexcept;
  Derived& operator=(const Derived& o);
  Derived& operator=(Derived&& o) noexcept;
  ~Derived() = default;

 private:
  void bind();  // the FieldRefs to viscous_in's fields
};

}  // namespace fluid
