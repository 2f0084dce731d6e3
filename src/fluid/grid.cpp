#include "fluid/grid.hpp"

#include <atomic>
#include <new>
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

// [raw, raw + 64 + offset + bytes): the pointer to free in the 8 bytes before the field.
void* allocate_field(std::size_t bytes) {
  static std::atomic<unsigned> count{0};
  const std::size_t offset = kLine * ((5 * count++) % (kPage / kLine));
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
    : nx(nx_), ny(ny_), nz(nz_), y(ny_, fy), z(nz_, fz) {
  set_dead({});
}

Box::Box(const lattice::Slab& s, int ny_, int nz_, Face fy, Face fz)
    : nx(s.count + 2 * s.halo), ny(ny_), nz(nz_), y(ny_, fy), z(nz_, fz), slab(s) {
  set_dead({});
}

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

Derived::Derived(std::size_t n)
    : chem(n),
      gx(n),
      gy(n),
      gz(n),
      sxx(n),
      syy(n),
      szz(n),
      sxy(n),
      sxz(n),
      syz(n),
      mu(n),
      vx(n),
      vy(n),
      vz(n) {}

}  // namespace fluid
