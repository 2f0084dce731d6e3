#include "fluid/grid.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "lattice/d3q15.hpp"

namespace fluid {

namespace {
constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kPage = 4096, kLine = 64;
}  // namespace

bool field_in_huge_pages(std::size_t bytes) {
  return bytes >= kHugePage;
}

// The offset within a page of the next `fields` fields (5 cache lines further for each), and
// of the first returned: every field, allocated alone or in a FieldBlock, at its own.
std::size_t next_offsets(unsigned fields) {
  static std::atomic<unsigned> count{0};
  return kLine * ((5 * count.fetch_add(fields)) % (kPage / kLine));
}

// [raw, raw + 64 + offset + bytes): the pointer to free in the 8 bytes before the field.
void* allocate_field(std::size_t bytes) {
  const std::size_t offset = next_offsets(1);
  const std::size_t total = bytes + kPage + kLine;
  char* raw = nullptr;
  if (field_in_huge_pages(bytes)) {
    raw = static_cast<char*>(::operator new(total, std::align_val_t(kHugePage)));
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    // A hint, before the first touch: where the kernel has none to give (transparent huge
    // pages off, or memory fragmented) the field stays in 4 KiB pages, as any other memory.
    (void)madvise(raw, total, MADV_HUGEPAGE);
#endif
  } else {
    raw = static_cast<char*>(::operator new(total));
  }
  const auto start =
      (reinterpret_cast<std::uintptr_t>(raw) + kLine + kLine - 1) / kLine * kLine + offset;
  char* p = reinterpret_cast<char*>(start);
  reinterpret_cast<char**>(p)[-1] = raw;
  return p;
}

void deallocate_field(void* p, std::size_t bytes) noexcept {
  char* raw = static_cast<char**>(p)[-1];
  if (field_in_huge_pages(bytes))
    ::operator delete(raw, std::align_val_t(kHugePage));
  else
    ::operator delete(raw);
}

Axis::Axis(int n_nodes, Face f)
    : n(n_nodes),
      face(f),
      minus(n_nodes),
      plus(n_nodes),
      minus_sign(n_nodes, 1.0),
      plus_sign(n_nodes, 1.0),
      minus_out(n_nodes, 0),
      plus_out(n_nodes, 0) {
  for (int j = 0; j < n; ++j) {
    minus[j] = j - 1;
    plus[j] = j + 1;
  }
  if (f == Face::periodic) {
    minus[0] = n - 1;
    plus[n - 1] = 0;
  } else {
    // Ghost j = -1 mirrors node 0, ghost j = n mirrors node n-1.
    minus[0] = 0;
    minus_sign[0] = -1.0;
    minus_out[0] = 1;
    plus[n - 1] = n - 1;
    plus_sign[n - 1] = -1.0;
    plus_out[n - 1] = 1;
  }
}

Box::Box(int nx_, int ny_, int nz_, Face fy, Face fz)
    : nx(nx_), ny(ny_), nz(nz_), px(row_pitch(nx_)), y(ny_, fy), z(nz_, fz) {
  set_dead({});
}

Box::Box(const lattice::Slab& s, int ny_, int nz_, Face fy, Face fz)
    : nx(s.count + 2 * s.halo),
      ny(ny_),
      nz(nz_),
      px(row_pitch(s.count + 2 * s.halo)),
      y(ny_, fy),
      z(nz_, fz),
      slab(s) {
  set_dead({});
}

namespace {
// The short edge runs of r into windows within [lo, hi), each node in one window: a window
// begins at the first node no window holds yet (or ends at hi).
void make_windows(Row& r, int lo, int hi) {
  constexpr int w = Row::kWindow;
  if (hi - lo < w) return;
  std::vector<Row::EdgeRun> longer;
  for (const Row::EdgeRun& e : r.edge_runs) {
    if (e.end - e.begin >= w) {
      longer.push_back(e);
      continue;
    }
    for (int x = e.begin; x < e.end; ++x) {
      if (r.windows.empty() || x >= r.windows.back().x + w) {
        Row::Window next{std::max(lo, std::min(x, hi - w)), {}};
        std::fill(std::begin(next.dead), std::end(next.dead), Row::kNotInWindow);
        r.windows.push_back(next);
      }
      r.windows.back().dead[x - r.windows.back().x] = e.dead;
    }
  }
  r.edge_runs = std::move(longer);
}
}  // namespace

void Box::set_dead(std::vector<unsigned char> mask) {
  dead = std::move(mask);
  rows.assign(std::size_t(ny) * nz, Row{});
  for (int zz = 0; zz < nz; ++zz)
    for (int yy = 0; yy < ny; ++yy) {
      Row& r = rows[std::size_t(yy) + std::size_t(ny) * zz];
      if (dead.empty()) {
        r.runs.push_back({x_begin(), x_end()});
        continue;
      }
      int run_start = -1;
      for (int x = x_begin(); x <= x_end(); ++x) {
        bool bulk = false;
        if (x < x_end()) {
          const std::size_t n = index(x, yy, zz);
          if (dead[n]) {
            r.dead.push_back(x);
          } else {
            std::uint16_t pattern = 0;  // bit i: the neighbour along c_i is dead
            for (int i = 1; i < lattice::Q; ++i) {
              const std::size_t m =
                  index(wrap_x(x + lattice::cx[i]), y.neighbour(yy, lattice::cy[i]),
                        z.neighbour(zz, lattice::cz[i]));
              if (dead[m]) pattern = std::uint16_t(pattern | (1u << i));
            }
            const bool edge = pattern != 0;
            if (edge) {
              r.edge.push_back(x);
              if (!slab.split() && (x == 0 || x == nx - 1)) {
                r.edge_wrap.push_back({x, x + 1, pattern});
              } else if (!r.edge_runs.empty() && r.edge_runs.back().end == x &&
                         r.edge_runs.back().dead == pattern) {
                ++r.edge_runs.back().end;
              } else {
                r.edge_runs.push_back({x, x + 1, pattern});
              }
            }
            bulk = !edge;
          }
        }
        if (bulk && run_start < 0) run_start = x;
        if (!bulk && run_start >= 0) {
          r.runs.push_back({run_start, x});
          run_start = -1;
        }
      }
      make_windows(r, std::max(1, x_begin()), std::min(nx - 1, x_end()));
    }
}

std::size_t Box::live_nodes() const {
  std::size_t n = 0;
  for (int zz = 0; zz < nz; ++zz)
    for (int yy = 0; yy < ny; ++yy)
      for (int x = x_begin(); x < x_end(); ++x)
        n += is_dead(index(x, yy, zz)) ? 0 : 1;
  return n;
}

namespace {
// The smallest stride for fields of n elements: n rounded up to a cache line, + 5 cache lines.
std::ptrdiff_t compact_stride(std::size_t n) {
  const std::ptrdiff_t line = std::ptrdiff_t(kLine / sizeof(real));
  return (std::ptrdiff_t(n) + line - 1) / line * line + 5 * line;
}
}  // namespace

FieldBlock::FieldBlock(int count, std::size_t n, std::ptrdiff_t stride) : n_(n), count_(count) {
  if (count <= 0) {
    count_ = 0;
    return;
  }
  static_assert(kBlockStride * std::ptrdiff_t(sizeof(real)) % std::ptrdiff_t(kHugePage) ==
                5 * kLine);
  const bool chosen = stride == 0;
  if (!chosen && stride < std::ptrdiff_t(n))
    throw std::invalid_argument("FieldBlock: a stride shorter than the fields");
#if !defined(__linux__)
  if (chosen) stride = compact_stride(n);  // no reservation without mmap: packed
#endif
  if (stride == 0)
    stride = std::ptrdiff_t(n) <= kBlockStride - 5 * std::ptrdiff_t(kLine / sizeof(real))
                 ? kBlockStride
                 : compact_stride(n);
  // At a 2 MiB boundary, then at the page offset of the next field (next_offsets): the fields
  // of the block take the offsets that count separate fields would (the stride adds 5 cache
  // lines a field), so that no two fields of the fluid share a set of the L1 cache (with the
  // block's fields at offsets of their own, 0 to 1920 bytes, collide ran 2x slower).
  const std::size_t offset = kLine + next_offsets(unsigned(count));  // as allocate_field's
  auto bytes_for = [&](std::ptrdiff_t s) {
    return (std::size_t(count - 1) * std::size_t(s) + n) * sizeof(real);
  };
#if defined(__linux__)
  void* m = MAP_FAILED;
  while (true) {
    map_bytes_ = bytes_for(stride) + kHugePage + offset;
    m = mmap(nullptr, map_bytes_, PROT_READ | PROT_WRITE,
             MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (m != MAP_FAILED) break;
    // The address space refused (ulimit -v): the fields packed, read one by one by the passes.
    if (chosen && stride != compact_stride(n)) {
      stride = compact_stride(n);
      continue;
    }
    const int error = errno;
    throw std::runtime_error("could not reserve " + std::to_string(map_bytes_ >> 20) + " MiB for " +
                             std::to_string(count) +
                             " fields of the fluid (mmap: " + std::strerror(error) + ")");
  }
  map_ = m;
  const auto start = (reinterpret_cast<std::uintptr_t>(m) + kHugePage - 1) / kHugePage * kHugePage;
  base_ = reinterpret_cast<real*>(start + offset);
#if defined(MADV_HUGEPAGE)
  if (field_in_huge_pages(n * sizeof(real)))
    (void)madvise(reinterpret_cast<void*>(start), bytes_for(stride) + offset, MADV_HUGEPAGE);
#endif
#else
  map_bytes_ = bytes_for(stride) + kHugePage + offset;
  map_ = ::operator new(map_bytes_, std::align_val_t(kHugePage));
  base_ = reinterpret_cast<real*>(static_cast<char*>(map_) + offset);
  for (int j = 0; j < count; ++j)
    std::fill(base_ + j * stride, base_ + j * stride + n, real(0));
#endif
  stride_ = stride;
}

void FieldBlock::release() noexcept {
  if (!map_) return;
#if defined(__linux__)
  munmap(map_, map_bytes_);
#else
  ::operator delete(map_, std::align_val_t(kHugePage));
#endif
  map_ = nullptr;
  base_ = nullptr;
}

FieldBlock::~FieldBlock() {
  release();
}

// A copy chooses its stride as a new block does (and so may fall back where the first did not).
FieldBlock::FieldBlock(const FieldBlock& o)
    : FieldBlock(o.count_, o.n_, o.stride_ == kBlockStride ? 0 : o.stride_) {
  for (int j = 0; j < count_; ++j)
    std::copy(o.field(j), o.field(j) + n_, field(j));
}

FieldBlock::FieldBlock(FieldBlock&& o) noexcept
    : base_(std::exchange(o.base_, nullptr)),
      map_(std::exchange(o.map_, nullptr)),
      map_bytes_(std::exchange(o.map_bytes_, 0)),
      n_(std::exchange(o.n_, 0)),
      stride_(std::exchange(o.stride_, 0)),
      count_(std::exchange(o.count_, 0)) {}

FieldBlock& FieldBlock::operator=(const FieldBlock& o) {
  if (this != &o) *this = FieldBlock(o);
  return *this;
}

FieldBlock& FieldBlock::operator=(FieldBlock&& o) noexcept {
  if (this != &o) {
    release();
    base_ = std::exchange(o.base_, nullptr);
    map_ = std::exchange(o.map_, nullptr);
    map_bytes_ = std::exchange(o.map_bytes_, 0);
    n_ = std::exchange(o.n_, 0);
    stride_ = std::exchange(o.stride_, 0);
    count_ = std::exchange(o.count_, 0);
  }
  return *this;
}

bool FieldRef::operator==(const FieldRef& o) const {
  return n_ == o.n_ && std::equal(begin(), end(), o.begin());
}

Derived::Derived(std::size_t n, std::ptrdiff_t block_stride)
    : chem(n), gx(n), gy(n), gz(n), viscous_in(kViscousIn, n, block_stride), vx(n), vy(n), vz(n) {
  bind();
}

void Derived::bind() {
  const std::size_t n = viscous_in.size();
  FieldRef* const refs[kViscousIn] = {&mu, &sxx, &syy, &szz, &sxy, &sxz, &syz};
  for (int j = 0; j < kViscousIn; ++j)
    *refs[j] = viscous_in.count() ? FieldRef(viscous_in.field(j), n) : FieldRef();
}

Derived::Derived(const Derived& o)
    : chem(o.chem),
      gx(o.gx),
      gy(o.gy),
      gz(o.gz),
      viscous_in(o.viscous_in),
      vx(o.vx),
      vy(o.vy),
      vz(o.vz),
      dead_derivatives(o.dead_derivatives),
      dead_viscous(o.dead_viscous) {
  bind();
}

Derived::Derived(Derived&& o) noexcept
    : chem(std::move(o.chem)),
      gx(std::move(o.gx)),
      gy(std::move(o.gy)),
      gz(std::move(o.gz)),
      viscous_in(std::move(o.viscous_in)),
      vx(std::move(o.vx)),
      vy(std::move(o.vy)),
      vz(std::move(o.vz)),
      dead_derivatives(o.dead_derivatives),
      dead_viscous(o.dead_viscous) {
  bind();
  o.bind();
}

Derived& Derived::operator=(const Derived& o) {
  if (this != &o) *this = Derived(o);
  return *this;
}

Derived& Derived::operator=(Derived&& o) noexcept {
  if (this != &o) {
    chem = std::move(o.chem);
    gx = std::move(o.gx);
    gy = std::move(o.gy);
    gz = std::move(o.gz);
    viscous_in = std::move(o.viscous_in);
    vx = std::move(o.vx);
    vy = std::move(o.vy);
    vz = std::move(o.vz);
    dead_derivatives = o.dead_derivatives;
    dead_viscous = o.dead_viscous;
    bind();
    o.bind();
  }
  return *this;
}

}  // namespace fluid
