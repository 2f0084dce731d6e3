// The fast form of the three fluid passes (Eqs. 5-16), the same equations as the plain ones in
// two_phase.cpp (the reference), arranged for speed (and products with 1/10 where it divides):
//  * each node gathers all of its 14 (or 15) neighbours at once, the accumulators in registers,
//    instead of one sweep of the row per direction;
//  * the directions are unrolled at compile time, so that every c_i component is a constant and
//    the products with 0 and +-1 vanish;
//  * the bulk of a row is one branch-free loop along x that the compiler vectorises; walls of the
//    box only change per-row constants (the neighbour row, the mirror sign, bounce-back), and so
//    do dead neighbours for the runs of nodes next to them that share one pattern of dead
//    neighbours (Row::EdgeRun: along a pipe's axis whole rows); in the finite-difference passes
//    the nodes at the periodic x ends take the same node functions one by one, their neighbours
//    along x at the other end of the neighbour rows;
//  * collide and stream computes each node's 30 populations once, into planes of a tile that stay
//    in L2 (with columns beyond the row's ends for the periodic x boundary), and each node sums
//    the 15 it pulls in registers.
// tests/app/test_kernel.cpp checks the fast passes against the reference to 1e-12 relative.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <utility>
#include <vector>

#include <omp.h>

#include "fluid/two_phase.hpp"
#include "lattice/d3q15.hpp"

// Everything below is inlined into the loops along x, so that they vectorise.
#define RBCFLOW_INLINE __attribute__((always_inline)) inline

namespace fluid::fast {

namespace {

using lattice::Q;

// Calls fn(std::integral_constant<int, I>) for I = First .. Q-1, unrolled.
template <int First, class Fn, int... I>
RBCFLOW_INLINE void unroll_impl(Fn&& fn, std::integer_sequence<int, I...>) {
  (fn(std::integral_constant<int, First + I>{}), ...);
}
template <int First, class Fn>
RBCFLOW_INLINE void for_directions(Fn&& fn) {
  unroll_impl<First>(fn, std::make_integer_sequence<int, Q - First>{});
}

// a += c v for a lattice component c in {-1, 0, 1} known at compile time (a: a register, or a
// field of the fluid's precision, added to in double).
template <int C, class T, class V>
RBCFLOW_INLINE void add_c(T& a, V v) {
  if constexpr (C == 1) a = T(a + v);
  if constexpr (C == -1) a = T(a - v);
}
// c0 v0 + c1 v1 + ... for constants c in {-1, 0, 1}, begun at the first nonzero term: not
// 0 + v, which the compiler must keep as an add (0 + -0 is +0), one vector add a term.
template <int C0, int... C, class T, class... V>
RBCFLOW_INLINE T signed_sum(T v0, V... v) {
  if constexpr (sizeof...(C) == 0) {
    if constexpr (C0 == 0) return T{};
    else if constexpr (C0 == 1) return v0;
    else return -v0;
  } else if constexpr (C0 == 0) {
    return signed_sum<C...>(v...);
  } else {
    T s = v0;
    if constexpr (C0 == -1) s = -v0;
    (add_c<C>(s, v), ...);
    return s;
  }
}
// c . (wx, wy, wz) for the constant c_I.
template <int I, class T>
RBCFLOW_INLINE T dot_c(T wx, T wy, T wz) {
  return signed_sum<lattice::cx[I], lattice::cy[I], lattice::cz[I]>(wx, wy, wz);
}

// Eight nodes along x in one vector (GCC's vector extension: an AVX-512 register with
// -march=native). The finite-difference passes take the bulk of a row in these explicitly: their
// 56 or 98 loads a node are then at fixed offsets from one pointer, where the compiler's own
// vectorisation of the loop gave each load a pointer of its own, most of them reloaded from the
// stack (docs/performance.md).
using v8 = double __attribute__((vector_size(64)));
RBCFLOW_INLINE v8 load8(const double* p) {
  v8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
// Stores a node's value (double) or eight nodes' (v8) into a field of the fluid's precision.
RBCFLOW_INLINE void put(real* p, double v) { *p = real(v); }
RBCFLOW_INLINE void put(real* p, v8 v) {
#ifdef RBCFLOW_SINGLE
  using v8f = float __attribute__((vector_size(32)));
  const v8f f = __builtin_convertvector(v, v8f);
  std::memcpy(p, &f, sizeof f);
#else
  std::memcpy(p, &v, sizeof v);
#endif
}
// p0 (Eq. 13) and the viscosity of fluid::viscosity, the same operations for a node or eight.
template <class T>
RBCFLOW_INLINE T p0_of(const PhaseFieldParams& pf, T phi) {
  return phi * pf.temperature / (1.0 - pf.b * phi) - pf.a * phi * phi;
}
template <class T>
RBCFLOW_INLINE T viscosity_of(const FluidParams& p, T phi) {
  const Coexistence& c = p.coexistence;
  T s = (phi - c.phi_min) * (1.0 / (c.phi_max - c.phi_min));
  if constexpr (std::is_same_v<T, double>) {
    s = std::clamp(s, 0.0, 1.0);
  } else {
    const T zero{}, one = zero + 1.0;
    s = s < zero ? zero : s;
    s = s > one ? one : s;
  }
  return p.mu_outer + (p.mu_inner - p.mu_outer) * s;
}

// The fields as plain pointers, read once per pass, so that the loops keep them in registers
// and know that what they write does not alias what they read.
struct In {
  const real* __restrict phi;
  const real* __restrict p;
  const real* __restrict ux;
  const real* __restrict uy;
  const real* __restrict uz;
  explicit In(const Fields& f) : phi(f.phi.data()), p(f.p.data()), ux(f.ux.data()), uy(f.uy.data()), uz(f.uz.data()) {}
};
struct Out {
  real* __restrict phi;
  real* __restrict p;
  real* __restrict ux;
  real* __restrict uy;
  real* __restrict uz;
  explicit Out(Fields& f) : phi(f.phi.data()), p(f.p.data()), ux(f.ux.data()), uy(f.uy.data()), uz(f.uz.data()) {}
};
template <class T>
struct DerivedView {
  T* __restrict chem;
  T* __restrict gx;
  T* __restrict gy;
  T* __restrict gz;
  T* __restrict sxx;
  T* __restrict syy;
  T* __restrict szz;
  T* __restrict sxy;
  T* __restrict sxz;
  T* __restrict syz;
  T* __restrict mu;
  T* __restrict vx;
  T* __restrict vy;
  T* __restrict vz;
  template <class D>
  explicit DerivedView(D& d)
      : chem(d.chem.data()), gx(d.gx.data()), gy(d.gy.data()), gz(d.gz.data()),
        sxx(d.sxx.data()), syy(d.syy.data()), szz(d.szz.data()), sxy(d.sxy.data()),
        sxz(d.sxz.data()), syz(d.syz.data()), mu(d.mu.data()), vx(d.vx.data()),
        vy(d.vy.data()), vz(d.vz.data()) {}
};

// What a finite-difference pass reads at one neighbour: its NF fields, u with the sign it takes
// there (model.md §3).
template <int NF, class T = double>
struct Vals {
  T v[NF];
};

// Eqs. 13-16 at node n (order parameter phi), from its 14 neighbours nb(I) (I = 1..14): phi, u.
// T: double for a node, v8 for eight (nodes n .. n + 7).
template <class T, class Nb>
RBCFLOW_INLINE void derivatives_at(const FluidParams& p, const DerivedView<real> d, std::size_t n,
                                   T phi, Nb&& nb) {
  T sum{}, gx{}, gy{}, gz{}, sxx{}, syy{}, szz{}, sxy{}, sxz{}, syz{};
  for_directions<1>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    constexpr int ex = lattice::cx[I], ey = lattice::cy[I], ez = lattice::cz[I];
    const Vals<4, T> k = nb(I);
    const T ph = k.v[0], ux = k.v[1], uy = k.v[2], uz = k.v[3];
    sum += ph;
    add_c<ex>(gx, ph);  // Eq. 15 (times 10)
    add_c<ey>(gy, ph);
    add_c<ez>(gz, ph);
    add_c<ex>(sxx, 2 * ux);  // S_ab = d_b u_a + d_a u_b (times 10)
    add_c<ey>(syy, 2 * uy);
    add_c<ez>(szz, 2 * uz);
    add_c<ey>(sxy, ux);
    add_c<ex>(sxy, uy);
    add_c<ez>(sxz, ux);
    add_c<ex>(sxz, uz);
    add_c<ez>(syz, uy);
    add_c<ey>(syz, uz);
  });
  // Products with 1/10 and 1/5, not divisions (within an ulp of the reference's quotients): 10
  // vector divisions a node fewer (the pass about 5 % faster, docs/performance.md).
  gx *= 0.1;
  gy *= 0.1;
  gz *= 0.1;
  const T lap = (sum - 14.0 * phi) * 0.2;  // Eq. 16
  const T grad2 = gx * gx + gy * gy + gz * gz;
  put(d.gx + n, gx);
  put(d.gy + n, gy);
  put(d.gz + n, gz);
  put(d.sxx + n, sxx * 0.1);
  put(d.syy + n, syy * 0.1);
  put(d.szz + n, szz * 0.1);
  put(d.sxy + n, sxy * 0.1);
  put(d.sxz + n, sxz * 0.1);
  put(d.syz + n, syz * 0.1);
  // The scalar of Eq. 10: p0(phi) - kappa phi lap(phi) - kappa/6 |grad phi|^2.
  put(d.chem + n, p0_of(p.phase, phi) - p.phase.kappa * phi * lap - p.phase.kappa / 6.0 * grad2);
  put(d.mu + n, viscosity_of(p, phi));
}

// V_a = d_b (mu S_ab) by Eq. 15 at node n from its 14 neighbours nb(I): mu, S_xx, S_yy, S_zz,
// S_xy, S_xz, S_yz.
template <class T, class Nb>
RBCFLOW_INLINE void viscous_force_at(const DerivedView<real> d, std::size_t n, T, Nb&& nb) {
  T vx{}, vy{}, vz{};
  for_directions<1>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    const Vals<7, T> k = nb(I);
    const T mu = k.v[0], sxx = k.v[1], syy = k.v[2], szz = k.v[3], sxy = k.v[4], sxz = k.v[5],
            syz = k.v[6];
    vx += mu * dot_c<I>(sxx, sxy, sxz);
    vy += mu * dot_c<I>(sxy, syy, syz);
    vz += mu * dot_c<I>(sxz, syz, szz);
  });
  put(d.vx + n, vx * 0.1);
  put(d.vy + n, vy * 0.1);
  put(d.vz + n, vz * 0.1);
}

struct StreamConstants {
  double kappa, rest_trace, pressure_drop;
  double cb[Q];  // 3 E_i c_i . body_force
};

// A node's fields as collide and stream needs them, loaded once into registers: the node's 30
// populations are computed from them (read through the views in each population's formula, every
// store to the populations could alias them, and the compiler loaded them again after each).
struct NodeFields {
  double phi, p, ux, uy, uz, gx, gy, gz, chem, sxx, syy, szz, sxy, sxz, syz, vx, vy, vz;
};
RBCFLOW_INLINE NodeFields load_node(const In f, const DerivedView<const real> d, std::size_t m) {
  return {f.phi[m], f.p[m],   f.ux[m],  f.uy[m],  f.uz[m],  d.gx[m],  d.gy[m],  d.gz[m], d.chem[m],
          d.sxx[m], d.syy[m], d.szz[m], d.sxy[m], d.sxz[m], d.syz[m], d.vx[m], d.vy[m], d.vz[m]};
}

// What the directions of one speed class share at a node (E = 1/9 faces, 1/72 corners; |c|^2 =
// 1, 3; F = 3 E): the parts of Eqs. 10-11 that c only enters through |c|^2.
struct ClassTerms {
  double f_even;  // F chem - 1.5 E kappa |c|^2 |grad phi|^2
  double phi3;    // 3 E phi
  double g_even;  // E (3 p - 1.5 |u|^2)
};
template <int I>
RBCFLOW_INLINE ClassTerms class_terms(const StreamConstants& k, const NodeFields& n, double gg,
                                      double uu) {
  constexpr double E = lattice::E[I];
  constexpr double c2 = double(lattice::cx[I] * lattice::cx[I] + lattice::cy[I] * lattice::cy[I] +
                               lattice::cz[I] * lattice::cz[I]);
  return {lattice::F[I] * n.chem - 1.5 * c2 * E * k.kappa * gg, 3.0 * E * n.phi,
          E * (3.0 * n.p - 1.5 * uu)};
}

// The populations that leave a node along c_I and along -c_I (Eqs. 10-11, without the body force,
// which the pull adds), from their parts even and odd in c (Eq. 14: G_ab c_a c_b = 4.5 (c.grad
// phi)^2 - 1.5 |c|^2 |grad phi|^2):
//   f^c = F chem + E kappa G_ab c_a c_b  +-  3 E phi c.u,
//   g^c = E (3 p - 1.5 |u|^2 + 4.5 (c.u)^2) + 0.75 E S_ab c_a c_b  +-  3 E (c.u + c.V).
// Into out[I], out[-I] (f) and out[Q + I], out[Q - I] (g), component stride `stride`; only the
// one along c_y = Cy unless Cy = 0.
template <int Cy, int I>
RBCFLOW_INLINE void store_pair(const StreamConstants& k, const NodeFields& n, const ClassTerms& t,
                               double* out, std::size_t stride) {
  constexpr int ex = lattice::cx[I], ey = lattice::cy[I], ez = lattice::cz[I];
  constexpr int J = lattice::opposite[I];
  constexpr double E = lattice::E[I];
  const double cu = dot_c<I>(n.ux, n.uy, n.uz), cg = dot_c<I>(n.gx, n.gy, n.gz),
               cv = dot_c<I>(n.vx, n.vy, n.vz);
  // S_ab c_a c_b: the diagonal's and twice the off-diagonal's terms.
  double Scc = signed_sum<ex * ex, ey * ey, ez * ez>(n.sxx, n.syy, n.szz);
  if constexpr (ex * ey != 0 || ex * ez != 0 || ey * ez != 0)
    Scc += 2.0 * signed_sum<ex * ey, ex * ez, ey * ez>(n.sxy, n.sxz, n.syz);
  const double f_even = t.f_even + 4.5 * E * k.kappa * (cg * cg), f_odd = t.phi3 * cu;
  const double g_even = t.g_even + 4.5 * E * (cu * cu) + 0.75 * E * Scc,
               g_odd = 3.0 * E * (cu + cv);
  if constexpr (Cy == 0 || ey == Cy) {
    out[I * stride] = f_even + f_odd;
    out[(Q + I) * stride] = g_even + g_odd;
  }
  if constexpr (Cy == 0 || -ey == Cy) {
    out[J * stride] = f_even - f_odd;
    out[(Q + J) * stride] = g_even - g_odd;
  }
}

// All 30 populations of a node (those along c_y = Cy unless Cy = 0): the rest particle (f with
// H = 1, g with the trace term of the exact pressure moment, model.md §2) and 7 pairs.
template <int Cy>
RBCFLOW_INLINE void store_populations(const StreamConstants& k, const NodeFields& n, double* out,
                                      std::size_t stride) {
  const double gg = n.gx * n.gx + n.gy * n.gy + n.gz * n.gz;
  const double uu = n.ux * n.ux + n.uy * n.uy + n.uz * n.uz;
  if constexpr (Cy == 0) {
    out[0] = n.phi + lattice::F[0] * n.chem;
    out[Q * stride] = lattice::E[0] * (3.0 * n.p - 1.5 * uu) - k.rest_trace * (n.sxx + n.syy + n.szz);
  }
  const ClassTerms face = class_terms<1>(k, n, gg, uu), corner = class_terms<7>(k, n, gg, uu);
  store_pair<Cy, 1>(k, n, face, out, stride);  // +-x
  store_pair<Cy, 2>(k, n, face, out, stride);  // +-y
  store_pair<Cy, 5>(k, n, face, out, stride);  // +-z
  store_pair<Cy, 7>(k, n, corner, out, stride);   // (1, 1, 1) and its opposite
  store_pair<Cy, 8>(k, n, corner, out, stride);   // (-1, 1, 1)
  store_pair<Cy, 9>(k, n, corner, out, stride);   // (-1, -1, 1)
  store_pair<Cy, 10>(k, n, corner, out, stride);  // (1, -1, 1)
}

// The finite-difference neighbours of the nodes of row (y, z): per direction, the index of the
// neighbour of node x is at[i] + x, and u has the sign sign[i] there. For nodes with no dead
// neighbour: the neighbour row at x + c_i; for a run of edge nodes (Row::EdgeRun), the directions
// of its dead neighbours point at the node itself with u reversed (fd_neighbour).
struct FdRow {
  std::size_t at[Q];
  double sign[Q];
  FdRow(const Box& box, int y, int z) {
    for (int i = 0; i < Q; ++i) {
      at[i] = box.index(0, box.y.neighbour(y, lattice::cy[i]), box.z.neighbour(z, lattice::cz[i])) +
              std::size_t(lattice::cx[i]);  // modulo 2^64: at[i] + x is the index for x >= 1
      sign[i] = box.y.sign(y, lattice::cy[i]) * box.z.sign(z, lattice::cz[i]);
    }
  }
  FdRow with_dead(std::uint16_t dead, std::size_t row) const {
    FdRow r = *this;
    for (int i = 1; i < Q; ++i) {
      if ((dead >> i) & 1u) {
        r.at[i] = row;
        r.sign[i] = -1.0;
      }
    }
    return r;
  }
};

// For collide and stream (the finite-difference passes go over a row in for_fd_nodes):
// bulk(x0, x1, dead) for every run of a row: the runs of nodes with no dead neighbour (dead = 0)
// and the runs of edge nodes (dead: their pattern of dead neighbours, Row::EdgeRun), those at
// x = 0 and nx - 1 of a whole box one node each (Row::edge_wrap). A run may begin at x = 0 or end
// at nx - 1 of a whole box, where the neighbours wrap across the periodic x boundary: the pull
// of collide and stream reads the populations' wrap columns there.
template <class Bulk>
RBCFLOW_INLINE void over_row(const Row& r, Bulk&& bulk) {
  for (const auto& [a, b] : r.runs)
    bulk(a, b, std::uint16_t(0));
  for (const Row::EdgeRun& e : r.edge_runs)
    bulk(e.begin, e.end, e.dead);
  for (const Row::EdgeRun& e : r.edge_wrap)
    bulk(e.begin, e.end, e.dead);
}

// The fields a finite-difference pass reads, copied once per tile into a window whose strides are
// constants: the rows of a tile and one row either side, in chunks of at most `chunk` nodes along
// x and one node either side, for the planes z - 1, z, z + 1 of the plane being computed. Each
// neighbour of a node is then at a fixed distance from the node in the window (x +- 1: a double,
// y +- 1: a row slot, z +- 1: one of three plane pointers), so that the vectorised loop keeps
// its addresses in registers (with a pointer per field and neighbour row it had 98 of them, most
// reloaded from the stack before each load: the passes ran at an instruction a cycle,
// docs/performance.md). Beyond a box wall a row or plane holds the mirror nodes, u reversed
// (fd_neighbour), so that the bulk loop is the same for every row.
namespace window {
constexpr int chunk = 128;                // nodes along x a window row holds, besides its ends
constexpr int pad = 8;                    // doubles before a chunk's first node (x - 1 at pad - 1)
constexpr int stride = chunk + 2 * pad;   // doubles per field of a row slot
constexpr int tile_rows = 8;              // rows a tile computes
constexpr int row_slots = tile_rows + 2;  // with the row below and the row above
}  // namespace window

// Fields [0, NF) of a pass, those in OddMask (bit j) odd: reversed at a mirror node.
template <int NF, unsigned OddMask>
struct FdWindow {
  static constexpr std::size_t row_size = std::size_t(NF) * window::stride;
  static constexpr std::size_t plane_size = window::row_slots * row_size;
  struct Plane {
    int z = -1;  // the source plane, -1: none
    double sign = 1.0;
  };
  std::vector<double> data;
  double* first = nullptr;  // 4 plane slots from a cache line boundary
  Plane held[4];

  void reset() {
    if (data.empty()) {
      data.resize(4 * plane_size + 8);
      const auto misaligned = reinterpret_cast<std::uintptr_t>(data.data()) % 64;
      first = data.data() + (misaligned == 0 ? 0 : (64 - misaligned) / sizeof(double));
    }
    for (Plane& h : held)
      h = Plane{};
  }
  double* slot(int s) { return first + std::size_t(s) * plane_size; }

  // Copies plane z_src (u times sign_z) of rows [ya - 1, yb] and nodes [x0 - 1, x1] (those in
  // the box) into plane slot s: row slot 0 the row below ya (a mirror row beyond a wall), then
  // the tile's rows, then the row above yb - 1.
  void fill(const Box& box, const std::array<const real*, NF>& src, int s, int z_src,
            double sign_z, int ya, int yb, int x0, int x1) {
    const int xa = std::max(x0 - 1, 0), xb = std::min(x1 + 1, box.nx);
    for (int r = 0; r <= yb - ya + 1; ++r) {
      int y = ya + r - 1;
      double sign = sign_z;
      if (r == 0) {
        y = box.y.neighbour(ya, -1);
        sign *= box.y.sign(ya, -1);
      } else if (r == yb - ya + 1) {
        y = box.y.neighbour(yb - 1, 1);
        sign *= box.y.sign(yb - 1, 1);
      }
      const std::size_t row = box.index(0, y, z_src);
      double* const out = slot(s) + std::size_t(r) * row_size + window::pad - x0;
      for (int j = 0; j < NF; ++j) {
        const real* const in = src[std::size_t(j)] + row;
        double* const o = out + std::size_t(j) * window::stride;
        const double sj = ((OddMask >> j) & 1u) ? sign : 1.0;
#pragma omp simd
        for (int x = xa; x < xb; ++x)
          o[x] = sj * in[x];
      }
    }
  }

  // The slots of planes z - 1, z, z + 1 (each from FdRow's neighbour and sign along z), filled
  // where they are not held yet.
  std::array<int, 3> planes(const Box& box, const std::array<const real*, NF>& src, int z, int ya,
                            int yb, int x0, int x1) {
    std::array<Plane, 3> want;
    for (int w = 0; w < 3; ++w)
      want[std::size_t(w)] = Plane{box.z.neighbour(z, w - 1), box.z.sign(z, w - 1)};
    auto same = [](const Plane& a, const Plane& b) { return a.z == b.z && a.sign == b.sign; };
    std::array<int, 3> at{-1, -1, -1};
    for (int w = 0; w < 3; ++w)
      for (int s = 0; s < 4; ++s)
        if (same(held[s], want[std::size_t(w)])) at[std::size_t(w)] = s;
    for (int w = 0; w < 3; ++w) {
      if (at[std::size_t(w)] >= 0) continue;
      int s = 0;
      while (s == at[0] || s == at[1] || s == at[2])
        ++s;
      fill(box, src, s, want[std::size_t(w)].z, want[std::size_t(w)].sign, ya, yb, x0, x1);
      held[s] = want[std::size_t(w)];
      for (int v = w; v < 3; ++v)
        if (same(want[std::size_t(v)], held[s])) at[std::size_t(v)] = s;
    }
    return at;
  }
};

// node(n, nb) at every live node n of the box, nb(I) the NF fields src at its finite-difference
// neighbour I (Vals<NF>, those in OddMask with the sign u takes there); dead(n) at the dead nodes
// if dead_too. The rows go in tiles of rows along y, swept along z, each tile by one thread, the
// tiles as many as a multiple of the threads (the paper's 56 rows: 8 tiles of 7). The bulk of a
// row is one vectorised loop over the window (FdWindow); the runs of edge nodes, which share a
// pattern of dead neighbours (Row::EdgeRun), and the nodes at x = 0 and nx - 1 of a whole box,
// whose neighbours wrap, read the fields through FdRow. Each node is computed on its own, so
// that neither the tiles nor the threads change a result.
template <int NF, unsigned OddMask, class Node, class Dead>
void for_fd_nodes(const Box& box, const std::array<const real*, NF>& src, Node&& node, Dead&& dead,
                  bool dead_too) {
  const int threads = omp_get_max_threads();
  int tiles = (box.ny + window::tile_rows - 1) / window::tile_rows;
  tiles = std::min((tiles + threads - 1) / threads * threads, box.ny);
  const int tile = (box.ny + tiles - 1) / tiles;
  tiles = (box.ny + tile - 1) / tile;
  const int chunks = (box.nx + window::chunk - 1) / window::chunk;
  const int chunk = (box.nx + chunks - 1) / chunks;
  // The fields at node m, the odd ones times sign.
  auto through = [&](std::size_t m, double sign) __attribute__((always_inline)) {
    Vals<NF> v;
    for (int j = 0; j < NF; ++j)
      v.v[j] = ((OddMask >> j) & 1u) ? sign * src[std::size_t(j)][m] : double(src[std::size_t(j)][m]);
    return v;
  };
#pragma omp parallel
  {
    static thread_local FdWindow<NF, OddMask> win;
#pragma omp for schedule(dynamic, 1)
    for (int t = 0; t < tiles; ++t) {
      const int ya = t * tile, yb = std::min(box.ny, ya + tile);
      for (int c = 0; c < chunks; ++c) {
        const int c0 = c * chunk, c1 = std::min(box.nx, c0 + chunk);
        win.reset();
        for (int z = 0; z < box.nz; ++z) {
          const std::array<int, 3> at = win.planes(box, src, z, ya, yb, c0, c1);
          for (int y = ya; y < yb; ++y) {
            const std::size_t row = box.index(0, y, z);
            const Row& r = box.row(y, z);
            // The window's row slot of y in the planes z - 1, z, z + 1, shifted so that [x] is
            // node x.
            const std::size_t own = std::size_t(y - ya + 1) * win.row_size + window::pad;
            const double* const w0 = win.slot(at[0]) + own - c0;
            const double* const w1 = win.slot(at[1]) + own - c0;
            const double* const w2 = win.slot(at[2]) + own - c0;
            // Node x's fields at its neighbour i from the window: one node (double) or eight.
            auto from_window = [w0, w1, w2](auto lanes, int x) __attribute__((always_inline)) {
              return [w0, w1, w2, x](int i) __attribute__((always_inline)) {
                const double* const w =
                    (lattice::cz[i] < 0 ? w0 : lattice::cz[i] > 0 ? w2 : w1) + x + lattice::cx[i] +
                    std::ptrdiff_t(lattice::cy[i]) * std::ptrdiff_t(FdWindow<NF, OddMask>::row_size);
                Vals<NF, decltype(lanes)> v;
                for (int j = 0; j < NF; ++j) {
                  if constexpr (std::is_same_v<decltype(lanes), v8>) v.v[j] = load8(w + j * window::stride);
                  else v.v[j] = w[j * window::stride];
                }
                return v;
              };
            };
            for (const auto& [ra, rb] : r.runs) {
              const int x0 = std::max(ra == 0 ? 1 : ra, c0),
                        x1 = std::min(rb == box.nx ? box.nx - 1 : rb, c1);
              if (x1 - x0 >= 8) {
                // Eight nodes at a time, the last eight ending at x1 (overlapping the eight before:
                // a node's values depend on its neighbours' inputs alone, so computing it twice
                // stores the same values).
                for (int x = x0; x < x1; x += 8) {
                  const int xv = std::min(x, x1 - 8);
                  node(row + std::size_t(xv), load8(w1 + xv), from_window(v8{}, xv));
                }
              } else {
                for (int x = x0; x < x1; ++x)
                  node(row + std::size_t(x), w1[x], from_window(0.0, x));
              }
            }
            if (c > 0) continue;
            // Once per row, through FdRow: the edge runs, and the nodes at the x ends of a whole
            // box, whose neighbours along -x (+x) are at the other end of their rows (the sum
            // wraps modulo 2^64 as at[i] does); a dead neighbour is the node itself with u
            // reversed (as fd_neighbour).
            const FdRow t0(box, y, z);
            auto end = [&](int x, std::uint16_t pattern) __attribute__((always_inline)) {
              const std::size_t n = row + std::size_t(x);
              node(n, double(src[0][n]), [&](int i) __attribute__((always_inline)) {
                if ((pattern >> i) & 1u) return through(n, -1.0);
                std::size_t m = t0.at[i] + std::size_t(x);
                if (x == 0 && lattice::cx[i] == -1) m += std::size_t(box.nx);
                if (x == box.nx - 1 && lattice::cx[i] == 1) m -= std::size_t(box.nx);
                return through(m, t0.sign[i]);
              });
            };
            for (const auto& [ra, rb] : r.runs) {
              if (ra == 0) end(0, 0);
              if (rb == box.nx && box.nx > 1) end(box.nx - 1, 0);
            }
            for (const Row::EdgeRun& e : r.edge_runs) {
              const FdRow u = t0.with_dead(e.dead, row);
#pragma omp simd
              for (int x = e.begin; x < e.end; ++x)
                node(row + std::size_t(x), double(src[0][row + std::size_t(x)]),
                     [&](int i) __attribute__((always_inline)) {
                       return through(u.at[i] + std::size_t(x), u.sign[i]);
                     });
            }
            for (const Row::EdgeRun& e : r.edge_wrap)
              end(e.begin, e.dead);
            if (dead_too)
              for (int x : r.dead)
                dead(row + std::size_t(x));
          }
        }
      }
    }
  }
}

}  // namespace

void compute_derivatives(const Box& box, const FluidParams& p, const Fields& fields,
                         Derived& derived) {
  const In f(fields);
  const DerivedView<real> d(derived);
  for_fd_nodes<4, 0b1110u>(
      box, {f.phi, f.ux, f.uy, f.uz},
      [&](std::size_t n, auto phi, auto&& nb) __attribute__((always_inline)) {
        derivatives_at(p, d, n, phi, nb);
      },
      [&](std::size_t n) {  // as the reference leaves them: no neighbours summed
        const double phi = f.phi[n];
        d.gx[n] = d.gy[n] = d.gz[n] = 0.0;
        d.sxx[n] = d.syy[n] = d.szz[n] = d.sxy[n] = d.sxz[n] = d.syz[n] = 0.0;
        d.chem[n] = p0(p.phase, phi) - p.phase.kappa * phi * (-14.0 * phi / 5.0);
        d.mu[n] = viscosity(p, phi);
      },
      !derived.dead_derivatives);
  derived.dead_derivatives = true;
}

void compute_viscous_force(const Box& box, Derived& derived) {
  const DerivedView<real> d(derived);
  for_fd_nodes<7, 0u>(
      box, {d.mu, d.sxx, d.syy, d.szz, d.sxy, d.sxz, d.syz},
      [&](std::size_t n, auto lanes, auto&& nb) __attribute__((always_inline)) {
        viscous_force_at(d, n, lanes, nb);
      },
      [&](std::size_t n) { d.vx[n] = d.vy[n] = d.vz[n] = 0.0; }, !derived.dead_viscous);
  derived.dead_viscous = true;
}

namespace {

// The populations of a tile's source rows (Eqs. 10-11, without the body force, which the pull
// adds), computed once per node and pulled from by the 9 rows around each: f^c_I and g^c_I for
// the 15 directions of a row of nx nodes (5 for the rows beside the tile, compute_row), for up
// to 3 planes z. The rows of a plane are the tile's rows and the row on each side; the tile is
// sized so that the 3 planes stay in L2.
// In a whole box each row of populations has a column x = -1 and x = nx beyond its ends: the
// populations that cross the periodic x boundary (wrap_columns), so that the pull of the nodes
// at x = 0 and nx - 1 is the bulk's.
struct Populations {
  static constexpr int pad = 8;  // columns before x = 0 and after nx - 1: a cache line of
                                 // doubles (x = -1 and nx are used)
  int nx = 0, rows = 0, stride = 0;
  std::vector<double> data;  // [plane slot][row slot][f_0 .. f_14, g_0 .. g_14][x + pad]
  double* first = nullptr;   // data's first cache line boundary: where the layout begins
  int plane_z[3];            // the plane each slot holds (-1: none)
  std::vector<int> row_y;    // the y of each row slot
  std::vector<int> row_cy;   // per row slot: 0, or the c_y of the only directions pulled from it
  std::vector<int> slot_of_y;  // ny entries, -1 where the tile has no such row

  void reset(const Box& box, int max_rows) {
    nx = box.nx;
    rows = max_rows;
    // Every component's x = 0 on a cache line boundary, whatever nx: stores of a node's 30
    // populations split across lines otherwise (the pass at nx = 105 took 1.8 times as long
    // as at 104, docs/performance.md).
    stride = (nx + 2 * pad + pad - 1) / pad * pad;
    data.resize(std::size_t(3) * rows * 2 * Q * std::size_t(stride) + pad);
    const auto misaligned = reinterpret_cast<std::uintptr_t>(data.data()) % (pad * sizeof(double));
    first = data.data() + (misaligned == 0 ? 0 : (pad * sizeof(double) - misaligned) / sizeof(double));
    slot_of_y.assign(std::size_t(box.ny), -1);
    row_y.reserve(std::size_t(max_rows));  // whichever tile this thread takes: no allocation
    row_cy.reserve(std::size_t(max_rows));
    for (int& z : plane_z)
      z = -1;
  }
  double* at(int plane, int row, int component) {
    return first + ((std::size_t(plane) * rows + row) * 2 * Q + component) * stride + pad;
  }
};

// The rows of tile [ya, yb) and the rows next to it that its rows pull from.
void tile_rows(const Box& box, int ya, int yb, Populations& pop) {
  for (int y : pop.row_y)
    pop.slot_of_y[std::size_t(y)] = -1;
  pop.row_y.clear();
  pop.row_cy.clear();
  auto add = [&](int y, int cy) {
    if (const int slot = pop.slot_of_y[std::size_t(y)]; slot >= 0) {
      // Already there: a tile row (all directions), or the row both below and above the tile
      // (periodic y, ny = tile + 1): pulled from along c_y = +1 and -1.
      if (pop.row_cy[std::size_t(slot)] != cy) pop.row_cy[std::size_t(slot)] = 0;
      return;
    }
    pop.slot_of_y[std::size_t(y)] = int(pop.row_y.size());
    pop.row_y.push_back(y);
    pop.row_cy.push_back(cy);
  };
  for (int y = ya; y < yb; ++y)
    add(y, 0);
  // The row below the tile is pulled from along c_y = +1 only, the row above along c_y = -1.
  if (!box.y.outside(ya, -1)) add(box.y.neighbour(ya, -1), 1);
  if (!box.y.outside(yb - 1, 1)) add(box.y.neighbour(yb - 1, 1), -1);
  for (int& z : pop.plane_z)
    z = -1;
}

// The populations that cross the periodic x boundary of a whole box into the columns beyond
// a row's ends: x = -1 holds those of x = nx - 1 that move along +x, x = nx those of x = 0 that
// move along -x, g with the pressure jump (outlet -> inlet gains 3 E_I dp, back loses it).
void wrap_columns(const Populations& pop, double* base, double dp) {
  const std::size_t stride = std::size_t(pop.stride);
  const std::ptrdiff_t last = pop.nx - 1, beyond = pop.nx;
  for (int i = 0; i < Q; ++i) {
    double* const f = base + std::size_t(i) * stride;
    double* const g = base + std::size_t(Q + i) * stride;
    const double jump = 3.0 * lattice::E[i] * dp;
    if (lattice::cx[i] == 1) {
      f[-1] = f[last];
      g[-1] = g[last] + jump;
    } else if (lattice::cx[i] == -1) {
      f[beyond] = f[0];
      g[beyond] = g[0] - jump;
    }
  }
}

// The populations of the node row at `row` into base (Populations::at), each node's fields
// loaded once; only those along c_y = Cy unless Cy = 0: a row next to the tile is pulled from by
// the tile's row beside it alone, along the 5 directions that point from it into the tile.
// (Function templates, not lambdas, in the loops: a closure there would not vectorise.)
template <int Cy>
void compute_row(const Box& box, const StreamConstants& k, const In f,
                 const DerivedView<const real> d, std::size_t row, double* base,
                 std::size_t stride) {
#pragma omp simd
  for (int x = 0; x < box.nx; ++x)
    store_populations<Cy>(k, load_node(f, d, row + std::size_t(x)), base + x, stride);
}

// The populations of every row slot of plane z into plane slot ps.
void compute_plane(const Box& box, const StreamConstants& k, const In f,
                   const DerivedView<const real> d, int z, int ps, Populations& pop) {
  for (int rs = 0; rs < int(pop.row_y.size()); ++rs) {
    const Row& r = box.row(pop.row_y[std::size_t(rs)], z);
    const std::size_t row = box.index(0, pop.row_y[std::size_t(rs)], z);
    // All dead: nothing pulls from it. (A slab's Row holds its own planes only; a ghost plane's
    // node, from the next slab, can carry flow where all of them are dead.)
    if (r.runs.empty() && r.edge.empty() &&
        (!box.slab.split() || (box.is_dead(row) && box.is_dead(row + std::size_t(box.nx - 1)))))
      continue;
    double* const base = pop.at(ps, rs, 0);
    const std::size_t stride = std::size_t(pop.stride);
    switch (pop.row_cy[std::size_t(rs)]) {
      case 1: compute_row<1>(box, k, f, d, row, base, stride); break;
      case -1: compute_row<-1>(box, k, f, d, row, base, stride); break;
      default: compute_row<0>(box, k, f, d, row, base, stride);
    }
    if (!box.slab.split()) wrap_columns(pop, base, k.pressure_drop);
  }
}

// Makes planes z - 1, z, z + 1 (those that exist) present in pop; returns their slots.
std::array<int, 3> ensure_planes(const Box& box, const StreamConstants& k, const In f,
                                 const DerivedView<const real> d, int z, Populations& pop) {
  std::array<int, 3> want{-1, z, -1}, slot{-1, -1, -1};
  if (!box.z.outside(z, -1)) want[0] = box.z.neighbour(z, -1);
  if (!box.z.outside(z, 1)) want[2] = box.z.neighbour(z, 1);
  auto wanted = [&](int pz) { return pz >= 0 && (pz == want[0] || pz == want[1] || pz == want[2]); };
  for (int w = 0; w < 3; ++w) {
    if (want[std::size_t(w)] < 0) continue;
    for (int ps = 0; ps < 3; ++ps)
      if (pop.plane_z[ps] == want[std::size_t(w)]) slot[std::size_t(w)] = ps;
    if (slot[std::size_t(w)] >= 0) continue;
    int free = 0;
    while (wanted(pop.plane_z[free]))
      ++free;
    compute_plane(box, k, f, d, want[std::size_t(w)], free, pop);
    pop.plane_z[free] = want[std::size_t(w)];
    slot[std::size_t(w)] = free;
  }
  return slot;
}

// The nodes [x0, x1) of row (y, z), dead: their pattern of dead neighbours: the moments of the
// 15 populations pulled from pop (Eqs. 5-9), summed in registers in direction order and stored
// once. Across the periodic x boundary of a whole box the pull reads the wrap columns.
RBCFLOW_INLINE void pull_bulk(const Box& box, const StreamConstants& k, const Out next,
                              std::size_t row, int y, int z, int x0, int x1, std::uint16_t dead,
                              const std::array<int, 3>& planes, Populations& pop) {
  // Per direction, where the arrivals of x come from (pf[x], pg[x]) and the body force they gain.
  const double* pf[Q];
  const double* pg[Q];
  double body[Q];
  const int own = pop.slot_of_y[std::size_t(y)];
  for (int i = 0; i < Q; ++i) {
    const int cx = lattice::cx[i], cy = lattice::cy[i], cz = lattice::cz[i];
    // Half-way bounce-back at a wall of the box or from a dead node (its source x - c_i is the
    // neighbour along c_opposite, bit `opposite` of `dead`): the population that left this node
    // along -c_i, without body force (model.md §3).
    const bool wall = box.y.outside(y, -cy) || box.z.outside(z, -cz) ||
                      ((dead >> lattice::opposite[i]) & 1u) != 0;
    if (wall) {
      pf[i] = pop.at(planes[1], own, lattice::opposite[i]);
      pg[i] = pop.at(planes[1], own, Q + lattice::opposite[i]);
      body[i] = 0.0;
    } else {
      const int rs = pop.slot_of_y[std::size_t(box.y.neighbour(y, -cy))];
      pf[i] = pop.at(planes[std::size_t(1 - cz)], rs, i) - cx;
      pg[i] = pop.at(planes[std::size_t(1 - cz)], rs, Q + i) - cx;
      body[i] = k.cb[i];
    }
  }
#pragma omp simd
  for (int x = x0; x < x1; ++x) {
    double phi = 0.0, p = 0.0, ux = 0.0, uy = 0.0, uz = 0.0;
    for_directions<0>([&](auto ic) __attribute__((always_inline)) {
      constexpr int I = decltype(ic)::value;
      phi += pf[I][x];
      const double g = pg[I][x] + body[I];
      p += g;
      add_c<lattice::cx[I]>(ux, g);
      add_c<lattice::cy[I]>(uy, g);
      add_c<lattice::cz[I]>(uz, g);
    });
    const std::size_t n = row + std::size_t(x);
    next.phi[n] = real(phi);
    next.p[n] = real(p * (1.0 / 3.0));
    next.ux[n] = real(ux);
    next.uy[n] = real(uy);
    next.uz[n] = real(uz);
  }
}

}  // namespace

void collide_and_stream(const Box& box, const FluidParams& p, const Fields& fields,
                        const Derived& derived, Fields& next_fields) {
  const In f(fields);
  const DerivedView<const real> d(derived);
  const Out next(next_fields);
  StreamConstants k{p.phase.kappa, p.exact_pressure_moment ? 0.25 : 0.0, p.pressure_drop, {}};
  for (int i = 0; i < Q; ++i)
    k.cb[i] = 3.0 * lattice::E[i] *
              (lattice::cx[i] * p.body_force[0] + lattice::cy[i] * p.body_force[1] +
               lattice::cz[i] * p.body_force[2]);
  const int nx = box.nx;
  // Tiles of rows along y, swept along z: 3 planes of a tile's populations (240 bytes a node)
  // in about 1 MB of the core's L2.
  constexpr double cache = 1.0e6;
  const int tile = std::min(std::max(int(cache / (3 * 2 * Q * 8.0 * nx)) - 2, 2), box.ny);
  const int tiles = (box.ny + tile - 1) / tile;
#pragma omp parallel
  {
    static thread_local Populations pop;
    pop.reset(box, tile + 2);
    pop.row_y.clear();
#pragma omp for schedule(dynamic, 1)
    for (int t = 0; t < tiles; ++t) {
      const int ya = t * tile, yb = std::min(box.ny, ya + tile);
      tile_rows(box, ya, yb, pop);
      for (int z = 0; z < box.nz; ++z) {
        const std::array<int, 3> planes = ensure_planes(box, k, f, d, z, pop);
        for (int y = ya; y < yb; ++y) {
          const std::size_t row = box.index(0, y, z);
          over_row(box.row(y, z),
                   [&](int x0, int x1, std::uint16_t dead) __attribute__((always_inline)) {
                     pull_bulk(box, k, next, row, y, z, x0, x1, dead, planes, pop);
                   });
        }
      }
    }
  }
}

}  // namespace fluid::fast

#undef RBCFLOW_INLINE
