// The fast form of the three fluid passes (Eqs. 5-16), the same equations as the plain ones in
// two_phase.cpp (the reference), arranged for speed (and products with 1/10 where it divides):
//  * each node gathers all of its 14 (or 15) neighbours at once, the accumulators in registers,
//    instead of one sweep of the row per direction (the viscous force's bulk by columns along
//    x: the sums of the 5 nodes at one x of a row and its corner rows once for the two nodes
//    beside them);
//  * the directions are unrolled at compile time, so that every c_i component is a constant and
//    the products with 0 and +-1 vanish;
//  * the bulk of a row is one branch-free loop along x, vectorised (by the compiler in collide's
//    populations and its pull next to walls and dead nodes, in explicit short vectors in the
//    finite-difference passes and in the pull of the other runs); walls of the
//    box only change per-row constants (the neighbour row, the mirror sign, bounce-back), and so
//    do dead neighbours for the runs of nodes next to them that share one pattern of dead
//    neighbours (Row::EdgeRun: along a pipe's axis whole rows); in the finite-difference passes
//    the nodes at the periodic x ends take the same node functions one by one, their neighbours
//    along x at the other end of the neighbour rows;
//  * collide and stream computes each node's 30 populations once, into planes of a tile that stay
//    in L2 and L3 (with columns beyond the row's ends for the periodic x boundary), and each node
//    sums the 15 it pulls in registers; a row's populations are formed in 2 sweeps (f and g of
//    the faces, then of the corners), in pairs of opposite directions from their parts even and
//    odd in c, each sweep loading a node's fields once into registers;
//  * before a loop starts a row, the lines that it is the first to read and that the hardware's
//    prefetcher would fetch late (the streams of many fields at once) are prefetched into L1, a
//    row ahead (for_rows) or a sweep ahead (compute_row).
//  * the finite-difference passes compute in fd_real, the fields' own type (float in a single
//    build, no conversion at the 14 neighbours: lattice/real.hpp), collide in double;
// tests/app/test_kernel.cpp checks the fast passes against the reference to 1e-12 relative.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

#include <omp.h>
#ifdef __FMA__
#include <immintrin.h>
#endif

#include "fluid/rounding.hpp"
#include "fluid/tiles.hpp"
#include "fluid/two_phase.hpp"
#include "lattice/d3q15.hpp"
#include "lattice/lanes.hpp"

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

// a += c v for a lattice component c in {-1, 0, 1} known at compile time (a: a register, of
// double or of fd_real, or a field of the fluid's precision, added to in double; or short
// vectors, a and v).
template <int C, class T, class V>
RBCFLOW_INLINE void add_c(T& a, V v) {
  if constexpr (C == 1) a = T(a + v);
  if constexpr (C == -1) a = T(a - v);
}
// c0 v0 + c1 v1 + ... for constants c in {-1, 0, 1}, begun at the first nonzero term: not
// 0 + v, which the compiler must keep as an add (0 + -0 is +0), one vector add a term. T: double
// or float, or a short vector of them.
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
template <int I>
RBCFLOW_INLINE double dot_c(double wx, double wy, double wz) {
  return signed_sum<lattice::cx[I], lattice::cy[I], lattice::cz[I]>(wx, wy, wz);
}
// The sums of S (Eq. 15, times 10) with the neighbour along c_I, where u is (ux, uy, uz):
// S_ab = d_b u_a + d_a u_b. T: fd_real, or a short vector of it (the same operations).
template <int I, class T>
RBCFLOW_INLINE void add_strain(T& sxx, T& syy, T& szz, T& sxy, T& sxz, T& syz, const T& ux,
                               const T& uy, const T& uz) {
  constexpr int ex = lattice::cx[I], ey = lattice::cy[I], ez = lattice::cz[I];
  add_c<ex>(sxx, 2 * ux);
  add_c<ey>(syy, 2 * uy);
  add_c<ez>(szz, 2 * uz);
  add_c<ey>(sxy, ux);
  add_c<ex>(sxy, uy);
  add_c<ez>(sxz, ux);
  add_c<ex>(sxz, uz);
  add_c<ez>(syz, uy);
  add_c<ey>(syz, uz);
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

// A neighbour for a finite difference: its index and the sign u takes there (model.md §3).
struct FdNeighbour {
  std::size_t m;
  lattice::fd_real sign;  // +-1, exact in float: no conversion where a sum uses it
};

// Eqs. 13-16 at node n from its 14 neighbours nb(I) (I = 1..14), in two passes over the box
// (compute_derivatives): those of phi, then those of u. One pass for both read 4 fields and
// wrote 11 at once, more streams from memory than the core keeps going (docs/performance.md,
// part 5 (12)); the two read and write disjoint fields, so that the memory moved is the same.
// (Two sweeps of each row within one pass, the streams as many at once, were no faster.)
// The gradient of phi (Eq. 15), the scalar of Eq. 10 (with the Laplacian, Eq. 16) and mu.
// The Laplacian's sum in float is of the neighbours' differences from the node (each exact where
// the two are within a factor 2, Sterbenz), not of their values less 14 phi: in the bulk of a
// phase the 14 values nearly cancel 14 phi, and their sum's round-off put chem 2.2e-6 of its
// largest value off the reference's (the differences: 2.0e-7, tests/app/test_kernel.cpp). In
// double the sum of the values stays, as before (the same bits).
inline constexpr bool kLaplacianOfDifferences = std::is_same_v<lattice::fd_real, float>;
template <class Nb>
RBCFLOW_INLINE void phi_derivatives_at(const FluidParams& p, const In f, const DerivedView<real> d,
                                       std::size_t n, Nb&& nb) {
  using T = lattice::fd_real;
  const T phi = f.phi[n];
  T sum = 0, gx = 0, gy = 0, gz = 0;
  for_directions<1>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    const T ph = f.phi[nb(I).m];
    sum += kLaplacianOfDifferences ? ph - phi : ph;
    add_c<lattice::cx[I]>(gx, ph);  // Eq. 15 (times 10)
    add_c<lattice::cy[I]>(gy, ph);
    add_c<lattice::cz[I]>(gz, ph);
  });
  // Products with 1/10 and 1/5, not divisions (within an ulp of the reference's quotients): 10
  // vector divisions a node fewer (the pass about 5 % faster, docs/performance.md).
  gx *= T(0.1);
  gy *= T(0.1);
  gz *= T(0.1);
  const T lap = (kLaplacianOfDifferences ? sum : sum - T(14) * phi) * T(0.2);  // Eq. 16
  const T grad2 = gx * gx + gy * gy + gz * gz;
  d.gx[n] = gx;
  d.gy[n] = gy;
  d.gz[n] = gz;
  // The scalar of Eq. 10: p0(phi) - kappa phi lap(phi) - kappa/6 |grad phi|^2; it and mu, the
  // node's own functions of phi, in double (p0's two terms nearly cancel).
  const double phid = phi;
  d.chem[n] =
      p0(p.phase, phid) - p.phase.kappa * phid * double(lap) - p.phase.kappa / 6.0 * double(grad2);
  d.mu[n] = viscosity(p, phid);
}

// S = grad u + grad u^T by Eq. 15, u with the sign of each neighbour (model.md §3).
template <class Nb>
RBCFLOW_INLINE void velocity_derivatives_at(const In f, const DerivedView<real> d, std::size_t n,
                                            Nb&& nb) {
  using T = lattice::fd_real;
  T sxx = 0, syy = 0, szz = 0, sxy = 0, sxz = 0, syz = 0;
  for_directions<1>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    const FdNeighbour k = nb(I);
    const T ux = k.sign * f.ux[k.m], uy = k.sign * f.uy[k.m], uz = k.sign * f.uz[k.m];
    add_strain<I>(sxx, syy, szz, sxy, sxz, syz, ux, uy, uz);
  });
  d.sxx[n] = sxx * T(0.1);
  d.syy[n] = syy * T(0.1);
  d.szz[n] = szz * T(0.1);
  d.sxy[n] = sxy * T(0.1);
  d.sxz[n] = sxz * T(0.1);
  d.syz[n] = syz * T(0.1);
}

// a b + c, one FMA where the build targets them. Where a sum's two terms are both products,
// GCC fuses one of them, and which one it chose differed between the node-by-node code and the
// bulk's vectors (different bits); written so, every product is fused by choice, not by
// GCC's. T: double or float, or a short vector of them (Lanes).
RBCFLOW_INLINE double fma_of(double a, double b, double c) {
  return __builtin_fma(a, b, c);
}
RBCFLOW_INLINE float fma_of(float a, float b, float c) {
  return __builtin_fmaf(a, b, c);
}
template <class T>
RBCFLOW_INLINE T mul_add(T a, T b, T c) {
  using E [[maybe_unused]] = lattice::element_t<T>;  // (unused without FMA)
#if defined(__FMA__)
  if constexpr (std::is_same_v<T, E>) {
    return fma_of(a, b, c);
#ifdef __AVX512F__
  } else if constexpr (std::is_same_v<E, double> && sizeof(T) == 64) {
    return T(_mm512_fmadd_pd(__m512d(a), __m512d(b), __m512d(c)));
  } else if constexpr (std::is_same_v<E, float> && sizeof(T) == 64) {
    return T(_mm512_fmadd_ps(__m512(a), __m512(b), __m512(c)));
#endif
  } else if constexpr (std::is_same_v<E, double>) {
    static_assert(sizeof(T) == 32);
    return T(_mm256_fmadd_pd(__m256d(a), __m256d(b), __m256d(c)));
  } else if constexpr (sizeof(T) == 16) {
    static_assert(std::is_same_v<E, float>);
    return T(_mm_fmadd_ps(__m128(a), __m128(b), __m128(c)));
  } else {
    static_assert(std::is_same_v<E, float> && sizeof(T) == 32);
    return T(_mm256_fmadd_ps(__m256(a), __m256(b), __m256(c)));
  }
#elif defined(__FP_FAST_FMA) || defined(__FP_FAST_FMAF)  // FMA in hardware, not x86's: by lane
  if constexpr (std::is_same_v<T, E>) {
    return fma_of(a, b, c);
  } else {
    T r;
    for (std::size_t i = 0; i < sizeof(T) / sizeof(E); ++i)
      r[i] = fma_of(E(a[i]), E(b[i]), E(c[i]));
    return r;
  }
#else
  return a * b + c;  // no FMA: nothing for GCC to fuse
#endif
}

// V_a = d_b (mu S_ab) by Eq. 15, its 14 terms grouped by columns along x. A column is the
// nodes at one x of a row and of its 4 corner rows, (c_y, c_z) = (1, 1), (-1, 1), (1, -1),
// (-1, -1) in this order; for the node at x,
//   10 V_a = P_a(x + 1) - P_a(x - 1) + Q_a(x + 1) + Q_a(x - 1) + F_a,
// P_a the sum of mu S_ax over a column's 5 nodes, Q_a that of mu (c_y S_ay + c_z S_az) over its
// 4 corners, F_a the 4 faces along y and z. The bulk computes each column once, for the nodes
// on both sides of it (viscous_block_run); the node-by-node code (viscous_force_at) sums the
// same products in the same order, so that both give the same bits.
template <class T>
struct ViscousColumn {
  T px, py, pz, qx, qy, qz;
};
inline constexpr int kCornerCy[4] = {1, -1, 1, -1};
inline constexpr int kCornerCz[4] = {1, 1, -1, -1};
// The field Derived::kMu, kSxx, ... of the view.
template <class T>
RBCFLOW_INLINE T* viscous_field(const DerivedView<T> d, int field) {
  T* const fields[] = {d.mu, d.sxx, d.syy, d.szz, d.sxy, d.sxz, d.syz};
  return fields[field];
}
// The bulk viscous force zeta grad(div u) that the flux correction adds below mu = 1/12
// (fluid/stability.hpp), where Bulk: V_a = d_b sigma_ab with sigma_ab = mu S_ab + h tr(S) delta_ab,
// h = zeta / 2 (tr S = 2 div u), so that the trace's gradient by Eq. 15 comes from the same
// neighbours and loads as the viscous force (add_bulk_viscous_force, its pass of its own, is the
// reference). The trace at node k from at(k, field):
template <class T, class At>
RBCFLOW_INLINE T strain_trace(At&& at, int k) {
  return (at(k, Derived::kSxx) + at(k, Derived::kSyy)) + at(k, Derived::kSzz);
}
// A column's sums from at(k, field): the field at its node k (0: the row's own, 1 + j: corner j);
// with Bulk, h tr(S) added to the diagonal's terms (h: zeta / 2).
template <class T, bool Bulk = false, class At>
RBCFLOW_INLINE ViscousColumn<T> viscous_column(At&& at, lattice::element_t<T> h = 0) {
  const T mu = at(0, Derived::kMu);
  ViscousColumn<T> c{mu * at(0, Derived::kSxx),
                     mu * at(0, Derived::kSxy),
                     mu * at(0, Derived::kSxz),
                     T{},
                     T{},
                     T{}};
  if constexpr (Bulk) c.px = mul_add(T{} + h, strain_trace<T>(at, 0), c.px);
  unroll_impl<0>(
      [&](auto jc) __attribute__((always_inline)) {
        constexpr int J = decltype(jc)::value, cy = kCornerCy[J], cz = kCornerCz[J];
        const T m = at(1 + J, Derived::kMu);
        const T sxx = at(1 + J, Derived::kSxx), syy = at(1 + J, Derived::kSyy),
                szz = at(1 + J, Derived::kSzz), sxy = at(1 + J, Derived::kSxy),
                sxz = at(1 + J, Derived::kSxz), syz = at(1 + J, Derived::kSyz);
        c.px = mul_add(m, sxx, c.px);
        c.py = mul_add(m, sxy, c.py);
        c.pz = mul_add(m, sxz, c.pz);
        if constexpr (J == 0) {
          c.qx = m * signed_sum<cy, cz>(sxy, sxz);
          c.qy = m * signed_sum<cy, cz>(syy, syz);
          c.qz = m * signed_sum<cy, cz>(syz, szz);
        } else {
          c.qx = mul_add(m, signed_sum<cy, cz>(sxy, sxz), c.qx);
          c.qy = mul_add(m, signed_sum<cy, cz>(syy, syz), c.qy);
          c.qz = mul_add(m, signed_sum<cy, cz>(syz, szz), c.qz);
        }
        if constexpr (Bulk) {  // h tr S c_a, each product fused by choice (mul_add)
          const T tr = (sxx + syy) + szz;
          c.px = mul_add(T{} + h, tr, c.px);
          c.qy = mul_add(T{} + lattice::element_t<T>(cy) * h, tr, c.qy);
          c.qz = mul_add(T{} + lattice::element_t<T>(cz) * h, tr, c.qz);
        }
      },
      std::make_integer_sequence<int, 4>{});
  return c;
}
// F_a from at(k, field): the field at face k (0: +y, 1: -y, 2: +z, 3: -z); with Bulk, h tr(S)
// added to the diagonal's terms (viscous_column).
template <class T, bool Bulk = false, class At>
RBCFLOW_INLINE std::array<T, 3> viscous_faces(At&& at, lattice::element_t<T> h = 0) {
  const T m0 = at(0, Derived::kMu), m1 = at(1, Derived::kMu), m2 = at(2, Derived::kMu),
          m3 = at(3, Derived::kMu);
  T fx = m0 * at(0, Derived::kSxy), fy = m0 * at(0, Derived::kSyy), fz = m0 * at(0, Derived::kSyz);
  fx = mul_add(-m1, at(1, Derived::kSxy), fx);
  fy = mul_add(-m1, at(1, Derived::kSyy), fy);
  fz = mul_add(-m1, at(1, Derived::kSyz), fz);
  fx = mul_add(m2, at(2, Derived::kSxz), fx);
  fy = mul_add(m2, at(2, Derived::kSyz), fy);
  fz = mul_add(m2, at(2, Derived::kSzz), fz);
  fx = mul_add(-m3, at(3, Derived::kSxz), fx);
  fy = mul_add(-m3, at(3, Derived::kSyz), fy);
  fz = mul_add(-m3, at(3, Derived::kSzz), fz);
  if constexpr (Bulk) {
    fy = mul_add(T{} + h, strain_trace<T>(at, 0) - strain_trace<T>(at, 1), fy);
    fz = mul_add(T{} + h, strain_trace<T>(at, 2) - strain_trace<T>(at, 3), fz);
  }
  return {fx, fy, fz};
}
// V_a (times 1, not 10) from the columns' sums at x + 1 (pp, qp) and x - 1 (pm, qm) and the
// faces' f.
template <class T>
RBCFLOW_INLINE T viscous_sum(T pp, T pm, T qp, T qm, T f) {
  return ((pp - pm) + (qp + qm) + f) * lattice::element_t<T>(0.1);
}
// The directions of a column's nodes as seen from the node beside it: the face along c_x = Sx,
// then the corners with c_x = Sx in the column's order.
template <int Sx>
inline constexpr int kColumnDirection[5] = {Sx == 1 ? 1 : 3, Sx == 1 ? 7 : 8, Sx == 1 ? 10 : 9,
                                            Sx == 1 ? 11 : 12, Sx == 1 ? 14 : 13};
inline constexpr int kFaceDirection[4] = {2, 4, 5, 6};  // +y, -y, +z, -z

// V at node n from its 14 neighbours nb(I), the bulk's grouping (above); with Bulk its bulk
// viscous force too (h: zeta / 2).
template <bool Bulk, class Nb>
RBCFLOW_INLINE void viscous_force_at(const DerivedView<real> d, std::size_t n, Nb&& nb,
                                     lattice::fd_real h) {
  using T = lattice::fd_real;
  auto column = [&](auto side) __attribute__((always_inline)) {
    constexpr int Sx = decltype(side)::value;
    return viscous_column<T, Bulk>(
        [&](int k, int field) __attribute__((always_inline)) {
          return T(viscous_field(d, field)[nb(kColumnDirection<Sx>[k]).m]);
        },
        h);
  };
  const ViscousColumn<T> cp = column(std::integral_constant<int, 1>{});
  const ViscousColumn<T> cm = column(std::integral_constant<int, -1>{});
  const std::array<T, 3> f = viscous_faces<T, Bulk>(
      [&](int k, int field) __attribute__((always_inline)) {
        return T(viscous_field(d, field)[nb(kFaceDirection[k]).m]);
      },
      h);
  d.vx[n] = viscous_sum(cp.px, cm.px, cp.qx, cm.qx, f[0]);
  d.vy[n] = viscous_sum(cp.py, cm.py, cp.qy, cm.qy, f[1]);
  d.vz[n] = viscous_sum(cp.pz, cm.pz, cp.qz, cm.qz, f[2]);
}

// The parts of a node's populations that one sweep of a row computes (store_populations): f or
// g, of the rest particle and the faces or of the corners.
constexpr int kPartF = 1, kPartG = 2, kPartFaces = 4, kPartCorners = 8;

struct StreamConstants {
  double kappa, rest_trace, pressure_drop;
  double cb[Q];  // 3 E_i c_i . body_force
  // phi's stochastic rounding in a single build (fluid/rounding.hpp): the step's seed, and the
  // box, whose row (y, z) gives its owned nodes' keys as row_key(y, z) + local x.
  std::uint64_t seed = 0;
  const Box* box = nullptr;
  std::uint64_t row_key(int y, int z) const {
    return fluid::row_key(box->slab, box->nx, box->ny, y, z);
  }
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
// one along c_y = Cy unless Cy = 0; only f, g or both as Part says (kPartF, kPartG).
template <int Cy, int Part, int I>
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
  constexpr bool f = (Part & kPartF) != 0, g = (Part & kPartG) != 0;
  if constexpr (Cy == 0 || ey == Cy) {
    if constexpr (f) out[I * stride] = f_even + f_odd;
    if constexpr (g) out[(Q + I) * stride] = g_even + g_odd;
  }
  if constexpr (Cy == 0 || -ey == Cy) {
    if constexpr (f) out[J * stride] = f_even - f_odd;
    if constexpr (g) out[(Q + J) * stride] = g_even - g_odd;
  }
}

// The populations of a node (those along c_y = Cy unless Cy = 0) that Part names: the rest
// particle (f with H = 1, g with the trace term of the exact pressure moment, model.md §2) and
// the 3 face pairs, or the 4 corner pairs; f, g or both. (The fields a part does not use are not
// loaded: the compiler drops their loads.)
template <int Cy, int Part>
RBCFLOW_INLINE void store_populations(const StreamConstants& k, const NodeFields& n, double* out,
                                      std::size_t stride) {
  const double gg = n.gx * n.gx + n.gy * n.gy + n.gz * n.gz;
  const double uu = n.ux * n.ux + n.uy * n.uy + n.uz * n.uz;
  if constexpr ((Part & kPartFaces) != 0) {
    if constexpr (Cy == 0 && (Part & kPartF) != 0) out[0] = n.phi + lattice::F[0] * n.chem;
    if constexpr (Cy == 0 && (Part & kPartG) != 0)
      out[Q * stride] =
          lattice::E[0] * (3.0 * n.p - 1.5 * uu) - k.rest_trace * (n.sxx + n.syy + n.szz);
    const ClassTerms face = class_terms<1>(k, n, gg, uu);
    store_pair<Cy, Part, 1>(k, n, face, out, stride);  // +-x
    store_pair<Cy, Part, 2>(k, n, face, out, stride);  // +-y
    store_pair<Cy, Part, 5>(k, n, face, out, stride);  // +-z
  }
  if constexpr ((Part & kPartCorners) != 0) {
    const ClassTerms corner = class_terms<7>(k, n, gg, uu);
    store_pair<Cy, Part, 7>(k, n, corner, out, stride);   // (1, 1, 1) and its opposite
    store_pair<Cy, Part, 8>(k, n, corner, out, stride);   // (-1, 1, 1)
    store_pair<Cy, Part, 9>(k, n, corner, out, stride);   // (-1, -1, 1)
    store_pair<Cy, Part, 10>(k, n, corner, out, stride);  // (1, -1, 1)
  }
}

// The finite-difference neighbours of the nodes of row (y, z): per direction, the index of the
// neighbour of node x is at[i] + x, and u has the sign sign[i] there. For nodes with no dead
// neighbour: the neighbour row at x + c_i; for a run of edge nodes (Row::EdgeRun), the directions
// of its dead neighbours point at the node itself with u reversed (fd_neighbour).
struct FdRow {
  std::size_t at[Q];
  lattice::fd_real sign[Q];
  bool all_plus = true;  // every sign 1: a row away from the box walls (most of them)
  FdRow(const Box& box, int y, int z) {
    for (int i = 0; i < Q; ++i) {
      at[i] = box.index(0, box.y.neighbour(y, lattice::cy[i]), box.z.neighbour(z, lattice::cz[i])) +
              std::size_t(lattice::cx[i]);  // modulo 2^64: at[i] + x is the index for x >= 1
      sign[i] = box.y.sign(y, lattice::cy[i]) * box.z.sign(z, lattice::cz[i]);
      all_plus = all_plus && sign[i] == 1.0;
    }
  }
  FdRow with_dead(std::uint16_t dead, std::size_t row) const {
    FdRow r = *this;
    for (int i = 1; i < Q; ++i) {
      if ((dead >> i) & 1u) {
        r.at[i] = row;
        r.sign[i] = -1.0;
        r.all_plus = false;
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

// The fields whose neighbours a finite-difference pass reads (phi; u's 3; mu and S, 7).
struct StencilFields {
  std::array<const real*, 7> field{};
  int count = 0;
  StencilFields(std::initializer_list<const real*> f) : count(int(f.size())) {
    if (f.size() > field.size()) throw std::logic_error("StencilFields: more than 7 fields");
    std::copy(f.begin(), f.end(), field.begin());
  }
  double bytes() const { return double(count) * sizeof(real); }  // a node's
};

// The lines of the row at index `row` (its x = 0) of each field into L1: the software prefetch
// that the hardware's does not issue early enough where a loop starts a row of many streams at
// once (docs/performance.md, part 5 (20): collide 8-10 % and the finite-difference passes 2-17 %
// shorter in paired runs, as the VM's state varied).
RBCFLOW_INLINE void prefetch_row(const real* const* field, int count, std::size_t row, int nx) {
  for (int j = 0; j < count; ++j)
    for (int x = 0; x < nx; x += kRowAlign)  // a cache line of values
      __builtin_prefetch(field[j] + row + std::size_t(x), 0, 3);
}
// The stencil's fields of row (y, z), unless its own nodes are all dead (then not read, but for
// the ghost nodes of a slab's row: only a prefetch missed).
RBCFLOW_INLINE void prefetch_row(const Box& box, const StencilFields& in, int y, int z) {
  if (box.row(y, z).all_dead()) return;
  prefetch_row(in.field.data(), in.count, box.index(0, y, z), box.nx);
}

// fn(y, z) for every row of the box, in the blocks of FdBlocks (tiles.hpp): tiles of rows along y
// swept along the planes of a thread's chunk, so that the planes z - 1, z, z + 1 of a tile stay
// in the core's L2 cache while the stencils read them (without tiles a plane of 64 rows of 128
// nodes of 22 fields already fills it); or, where 3 whole planes of the fields the stencil reads
// fit in a quarter of it, one tile of all the rows, whose fields stream from memory in runs of
// whole planes, not of a tile's rows (phi's pass 1.87 -> 1.45 ns a node at 128 x 64 x 64 on 2
// threads, docs/performance.md, part 5 (17)). Each thread takes the same chunk of planes at
// every call (thread_share), as in collide. Each node is computed on its own, so neither the
// blocks nor the order change a result.
// Before each row the stencil's fields of the row that the next row reads first, which no row
// before it has read: (y + 2, z + 1) for the next row (y + 1, z); for the tile's last row, the
// rows y0 - 1, y0, y0 + 1 of plane z + 2 for the next plane's first row (y0, z + 1). The other
// rows a stencil reads were read a plane before and are in L2 (but on a block's first plane,
// which the hardware's prefetcher fetches).
template <class Fn>
void for_rows(const Box& box, const StencilFields& in, Fn&& fn) {
  const FdBlocks blocks(box.nx, box.ny, box.nz, in.bytes(), omp_get_max_threads());
#pragma omp parallel
  {
    const ThreadShare share =
        thread_share(blocks.count(), omp_get_num_threads(), omp_get_thread_num());
    for (int b = share.begin; b < share.end; ++b) {
      const int t = blocks.tile(b), c = blocks.chunk(b);
      const int y0 = blocks.tiles.begin(t), y1 = blocks.tiles.end(t);
      for (int z = blocks.chunks.begin(c); z < blocks.chunks.end(c); ++z) {
        const int z1 = box.z.neighbour(z, 1), z2 = box.z.neighbour(z1, 1);
        for (int y = y0; y < y1; ++y) {
          if (y + 1 < y1) {
            prefetch_row(box, in, box.y.neighbour(box.y.neighbour(y, 1), 1), z1);
          } else if (z + 1 < blocks.chunks.end(c)) {
            for (int d = -1; d <= 1; ++d)
              prefetch_row(box, in, box.y.neighbour(y0, d), z2);
          }
          fn(y, z);
        }
      }
    }
  }
}

// node(n, nb) at every live node n of the box, nb(I) its finite-difference neighbours; dead(n)
// at the dead nodes if dead_too. The bulk of each row is one vectorised loop. in: the fields
// whose neighbours node reads (for_rows' blocks and prefetches).
// With bulk0 given, bulk0(row, u, x0, x1, pattern) takes the runs of nodes away from the
// periodic x ends instead: those with no dead neighbour (pattern 0, u the row's FdRow) and the
// runs of edge nodes (Row::EdgeRun: pattern their dead neighbours, u the FdRow with_dead). row:
// the index of the row's x = 0. Edge runs by GCC's vectorised loop over node took 2.3 times as
// long a node as the bulk in the paper's pipe, a fifth of its fluid step for a tenth of its
// nodes (docs/performance.md, part 5 (23)).
// window(row, t, w) takes the windows of the row (Row::windows; t its FdRow), which without
// bulk0 go node by node.
template <class Node, class Dead, class Bulk0 = std::nullptr_t, class Window = std::nullptr_t>
void for_fd_nodes(const Box& box, const StencilFields& in, Node&& node, Dead&& dead, bool dead_too,
                  Bulk0&& bulk0 = nullptr, Window&& window = nullptr) {
  for_rows(box, in, [&](int y, int z) {
    const FdRow t(box, y, z);
    const std::size_t row = box.index(0, y, z);
    const Row& r = box.row(y, z);
    auto bulk = [&](int x0, int x1, std::uint16_t pattern) __attribute__((always_inline)) {
      // The row's table itself for the bulk (not a copy of it a run); an edge run's of its own.
      std::optional<FdRow> edge;
      if (pattern != 0) edge = t.with_dead(pattern, row);
      const FdRow& u = pattern == 0 ? t : *edge;
      if constexpr (!std::is_same_v<std::decay_t<Bulk0>, std::nullptr_t>) {
        bulk0(row, u, x0, x1, pattern);
        return;
      }
#pragma omp simd
      for (int x = x0; x < x1; ++x)
        node(row + std::size_t(x), [&](int i) __attribute__((always_inline)) {
          return FdNeighbour{u.at[i] + std::size_t(x), u.sign[i]};
        });
    };
    // A node at x = 0 or nx - 1 of a whole box, on its own: its neighbours along -x (+x) are at
    // the other end of their rows (the sum wraps modulo 2^64 as at[i] does); a dead one is the
    // node itself with u reversed (as fd_neighbour).
    auto end = [&](int x, std::uint16_t pattern) __attribute__((always_inline)) {
      const std::size_t n = row + std::size_t(x);
      node(n, [&](int i) __attribute__((always_inline)) {
        if ((pattern >> i) & 1u) return FdNeighbour{n, -1.0};
        std::size_t m = t.at[i] + std::size_t(x);
        if (x == 0 && lattice::cx[i] == -1) m += std::size_t(box.nx);
        if (x == box.nx - 1 && lattice::cx[i] == 1) m -= std::size_t(box.nx);
        return FdNeighbour{m, t.sign[i]};
      });
    };
    for (const auto& [x0, x1] : r.runs) {
      bulk(x0 == 0 ? 1 : x0, x1 == box.nx ? box.nx - 1 : x1, 0);
      if (x0 == 0) end(0, 0);
      if (x1 == box.nx && box.nx > 1) end(box.nx - 1, 0);
    }
    for (const Row::EdgeRun& e : r.edge_runs)
      bulk(e.begin, e.end, e.dead);
    for (const Row::Window& w : r.windows) {
      if constexpr (!std::is_same_v<std::decay_t<Window>, std::nullptr_t>) {
        window(row, t, w);
      } else {
        for (int j = 0; j < Row::kWindow; ++j)
          if (w.dead[j] != Row::kNotInWindow) {
            const FdRow u = t.with_dead(w.dead[j], row);
            const std::size_t x = std::size_t(w.x + j);
            node(
                row + x, [&](int i) __attribute__((always_inline)) {
                  return FdNeighbour{u.at[i] + x, u.sign[i]};
                });
          }
      }
    }
    for (const Row::EdgeRun& e : r.edge_wrap)
      end(e.begin, e.dead);
    if (dead_too)
      for (int x : r.dead)
        dead(row + std::size_t(x));
  });
}

// The bulk of the finite-difference passes in explicit short vectors (phi_block_run,
// velocity_block_run, viscous_block_run): L nodes of a row at a time, each neighbour's fields
// read from one index (u's three fields) or one address (the block of mu and S, its fields at
// constant offsets). The index or address goes through an empty asm, so that the compiler keeps
// it as one register: otherwise it forms every field's address at every neighbour as an
// induction variable of its own (42 for u, 98 for mu and S) and reloads them from the stack,
// as in the plain loop; and a loop with an asm in it is not vectorised, hence the vectors.
// L = 4 (256 bits of doubles; of floats 128, in a single build without AVX-512, not measured),
// or 8 (512 bits) for the derivatives where the core has AVX-512:
// on Zen 5 8 lanes took the derivatives 8-9 % faster and the viscous force 12-18 % slower
// (docs/performance.md, part 5 (16); by columns, 4 and 8 lanes took it about as long, part 5
// (18)); GCC 12 takes the machine's -march=native as preferring 256 bits, so that only the
// explicit vectors are 512 bits wide. In single precision the viscous force takes 8 lanes too
// (256 bits of float): while its sums were in double, each of its 7 fields at 14 neighbours
// converted, 8 lanes (256 bits read, 512 converted) took half the conversion instructions a node
// and its pass 24-28 % shorter than 4 (docs/performance.md, part 5 (24)); since part 5 (25) the
// finite-difference passes sum in float (lattice/real.hpp), with no conversion at all.
using lattice::Lanes;
#ifdef __AVX512F__
constexpr int kDerivativeLanes = 8;
#else
constexpr int kDerivativeLanes = 4;
#endif
#if defined(RBCFLOW_SINGLE) && defined(__AVX512F__)
constexpr int kViscousLanes = 8;
#else
constexpr int kViscousLanes = 4;
#endif
// (Vectors by reference: by value, a build without AVX warns of an ABI change.)
// Hold: the value loaded once and kept in a register. GCC 12 otherwise folds the load into each
// operation that uses it: phi enters 2 to 4 sums, 51 loads in a 4-node step of the phi bulk
// where 20 hold them. In the viscous bulk holding took 83 loads and 207 instructions where
// folding took 113 and 164, and it ran 3-14 % slower: there the compiler's choice stands.
// V: L doubles (Lanes<L>::D) or L values of fd_real (Lanes<L>::F; the fields' own type, no
// conversion).
template <int L, bool Hold = true, class V>
RBCFLOW_INLINE void load(V& v, const real* p) {
  typename Lanes<L>::R r;
  std::memcpy(&r, p, sizeof r);
  v = __builtin_convertvector(r, V);
#ifdef __AVX512F__
  if constexpr (Hold) asm("" : "+v"(v));
#elif defined(__AVX__)
  if constexpr (Hold) asm("" : "+x"(v));
#endif
}
template <int L, class V>
RBCFLOW_INLINE void store(real* p, const V& v) {
  const auto r = __builtin_convertvector(v, typename Lanes<L>::R);
  std::memcpy(p, &r, sizeof r);
}
// The element `bytes` bytes after p (a multiple of the element's size, in p's array).
RBCFLOW_INLINE const real* at_offset(const real* p, std::size_t bytes) {
  return reinterpret_cast<const real*>(reinterpret_cast<const char*>(p) + bytes);
}
// Which lanes of a vector of nodes a pass computes, and what a lane's dead neighbours read.
// AllLanes: every lane, with no dead neighbour but those its FdRow points at the node itself (a
// run of one pattern, FdRow::with_dead). WindowLanes: the L lanes from a window of
// Row::windows, each with its own pattern: a dead neighbour's value is the node's own, u
// reversed (stand_in), as fd_neighbour gives, and the lanes not in the window keep the values
// their fields hold (put blends them in: a node of the same row, which the same thread takes).
struct AllLanes {
  template <class V>
  RBCFLOW_INLINE V neighbour(int, const V& v, const V&) const {
    return v;
  }
  template <int L, class V>
  RBCFLOW_INLINE void put(real* p, const V& v) const {
    store<L>(p, v);
  }
};
// L lanes' patterns (U) and the same as lanes of 64 and of 32 bits, a double's (M) and a
// float's (M32): a selection between vectors takes a mask of their lanes' width.
template <int L>
struct LaneBits;
template <>
struct LaneBits<4> {
  using U = std::uint16_t __attribute__((vector_size(4 * sizeof(std::uint16_t))));
  using M = std::int64_t __attribute__((vector_size(4 * sizeof(std::int64_t))));
  using M32 = std::int32_t __attribute__((vector_size(4 * sizeof(std::int32_t))));
};
template <>
struct LaneBits<8> {
  using U = std::uint16_t __attribute__((vector_size(8 * sizeof(std::uint16_t))));
  using M = std::int64_t __attribute__((vector_size(8 * sizeof(std::int64_t))));
  using M32 = std::int32_t __attribute__((vector_size(8 * sizeof(std::int32_t))));
};
template <int L>
struct WindowLanes {
  typename LaneBits<L>::M bits;      // the lanes' patterns
  typename LaneBits<L>::M32 bits32;  // the same, for vectors of floats
  explicit WindowLanes(const std::uint16_t* dead) {
    typename LaneBits<L>::U u;
    std::memcpy(&u, dead, sizeof u);
    bits = __builtin_convertvector(u, typename LaneBits<L>::M);
    bits32 = __builtin_convertvector(u, typename LaneBits<L>::M32);
  }
  // The patterns as lanes of V's width.
  template <class V>
  RBCFLOW_INLINE auto bits_for() const {
    if constexpr (sizeof(lattice::element_t<V>) == 8)
      return bits;
    else
      return bits32;
  }
  // v, or stand_in in the lanes whose neighbour along c_i is dead.
  template <class V>
  RBCFLOW_INLINE V neighbour(int i, const V& v, const V& stand_in) const {
    return (bits_for<V>() & (1 << i)) != 0 ? stand_in : v;
  }
  template <int L2, class V>
  RBCFLOW_INLINE void put(real* p, const V& v) const {
    static_assert(L2 == L);
    V old;
    load<L, false>(old, p);
    store<L>(p, (bits_for<V>() & Row::kNotInWindow) == 0 ? v : old);
  }
};
// f(x, WindowLanes<L>) for each vector of L lanes of window w that holds a node of it (L divides
// Row::kWindow).
template <int L, class F>
RBCFLOW_INLINE void window_vectors(const Row::Window& w, F&& f) {
  static_assert(Row::kWindow % L == 0);
  for (int j = 0; j < Row::kWindow; j += L)
    if (std::any_of(w.dead + j, w.dead + j + L,
                    [](std::uint16_t b) { return b != Row::kNotInWindow; }))
      f(w.x + j, WindowLanes<L>(w.dead + j));
}

// lanes(x) for x = x0, x0 + L, ... of a run [x0, x1); its last nodes, fewer than L, taken with
// the nodes before them as the run's last L (those computed twice: each node's value is its
// own, the same bits); one(x) for each node of a run shorter than L.
template <int L, class Lanes, class One>
RBCFLOW_INLINE void in_vectors(int x0, int x1, Lanes&& lanes, One&& one) {
  if (x1 - x0 < L) {  // too short for a vector
    for (int x = x0; x < x1; ++x)
      one(x);
    return;
  }
  int x = x0;
  for (; x + L <= x1; x += L)
    lanes(x);
  if (x < x1) lanes(x1 - L);
}
// in_vectors for a run of a finite-difference pass, whose neighbours are t's: a run shorter
// than L by node(n, nb).
template <int L, class Lanes, class Node>
RBCFLOW_INLINE void vector_run(const FdRow& t, std::size_t row, int x0, int x1, Lanes&& lanes,
                               Node&& node) {
  in_vectors<L>(
      x0, x1, lanes, [&](int x) __attribute__((always_inline)) {
        node(
            row + std::size_t(x), [&](int i) __attribute__((always_inline)) {
              return FdNeighbour{t.at[i] + std::size_t(x), t.sign[i]};
            });
      });
}

// The gradient of phi, chem and mu (phi_derivatives_at, the same operations in the same order)
// at the L nodes from x of a row, the lanes of `lanes` (AllLanes, WindowLanes): each
// neighbour's phi loaded once (GCC folded it into each of the 2 to 4 sums it enters: 51 loads a
// 4-node step, 20 so).
template <int L, class Mask>
RBCFLOW_INLINE void phi_lanes(const FluidParams& p, const In f, const DerivedView<real> d,
                              const FdRow& t, std::size_t row, int x, const Mask& lanes) {
  using V = typename Lanes<L>::F;
  using E = lattice::fd_real;
  const std::size_t n = row + std::size_t(x);
  V phi;
  load<L>(phi, f.phi + n);
  V sum = {}, gx = sum, gy = sum, gz = sum;
  for_directions<1>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    const real* q = f.phi + (t.at[I] + std::size_t(x));
    asm("" : "+r"(q));
    V ph;
    load<L>(ph, q);
    ph = lanes.neighbour(I, ph, phi);
    sum += kLaplacianOfDifferences ? ph - phi : ph;
    add_c<lattice::cx[I]>(gx, ph);  // Eq. 15 (times 10)
    add_c<lattice::cy[I]>(gy, ph);
    add_c<lattice::cz[I]>(gz, ph);
  });
  gx *= E(0.1);
  gy *= E(0.1);
  gz *= E(0.1);
  const V lap = (kLaplacianOfDifferences ? sum : sum - E(14) * phi) * E(0.2);  // Eq. 16
  const V grad2 = gx * gx + gy * gy + gz * gz;
  lanes.template put<L>(d.gx + n, gx);
  lanes.template put<L>(d.gy + n, gy);
  lanes.template put<L>(d.gz + n, gz);
  using D = typename Lanes<L>::D;
  const D phid = __builtin_convertvector(phi, D), lapd = __builtin_convertvector(lap, D),
          grad2d = __builtin_convertvector(grad2, D);
  lanes.template put<L>(d.chem + n, p0_of(p.phase, phid) - p.phase.kappa * phid * lapd -
                                        p.phase.kappa / 6.0 * grad2d);
  lanes.template put<L>(d.mu + n, viscosity_of(p, phid));
}
// phi_lanes on a run of one pattern of dead neighbours (t's), L nodes at a time.
template <class Node>
RBCFLOW_INLINE void phi_block_run(const FluidParams& p, const In f, const DerivedView<real> d,
                                  const FdRow& t, std::size_t row, int x0, int x1, Node&& node) {
  constexpr int L = kDerivativeLanes;
  auto lanes = [&](int x) __attribute__((always_inline)) {
    phi_lanes<L>(p, f, d, t, row, x, AllLanes{});
  };
  vector_run<L>(t, row, x0, x1, lanes, node);
}

// S by Eq. 15 (velocity_derivatives_at, the same operations in the same order) at the L nodes
// from x of a row, the lanes of `lanes`: u's three fields at one index a neighbour, from their
// own first elements (kept in registers). AllPlus: every sign 1 (a row away from the box walls),
// u * 1 being u.
template <int L, bool AllPlus, class Mask>
RBCFLOW_INLINE void velocity_lanes(const In f, const DerivedView<real> d, const FdRow& t,
                                   std::size_t row, int x, const Mask& lanes) {
  using V = typename Lanes<L>::F;
  using E = lattice::fd_real;
  const std::size_t n = row + std::size_t(x);
  V mx = {}, my = {}, mz = {};  // u reversed: a dead neighbour's stand-in (windows only)
  if constexpr (!std::is_same_v<Mask, AllLanes>) {
    load<L, false>(mx, f.ux + n);
    load<L, false>(my, f.uy + n);
    load<L, false>(mz, f.uz + n);
    mx = -mx;
    my = -my;
    mz = -mz;
  }
  V sxx = {}, syy = sxx, szz = sxx, sxy = sxx, sxz = sxx, syz = sxx;
  for_directions<1>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    // The neighbour's offset in bytes through the asm (an index there would be scaled by a
    // shift of its own at every neighbour).
    std::size_t b = (t.at[I] + std::size_t(x)) * sizeof(real);
    asm("" : "+r"(b));
    V ux, uy, uz;
    load<L>(ux, at_offset(f.ux, b));
    load<L>(uy, at_offset(f.uy, b));
    load<L>(uz, at_offset(f.uz, b));
    if constexpr (!AllPlus) {
      ux = t.sign[I] * ux;
      uy = t.sign[I] * uy;
      uz = t.sign[I] * uz;
    }
    ux = lanes.neighbour(I, ux, mx);
    uy = lanes.neighbour(I, uy, my);
    uz = lanes.neighbour(I, uz, mz);
    add_strain<I>(sxx, syy, szz, sxy, sxz, syz, ux, uy, uz);
  });
  lanes.template put<L>(d.sxx + n, sxx * E(0.1));
  lanes.template put<L>(d.syy + n, syy * E(0.1));
  lanes.template put<L>(d.szz + n, szz * E(0.1));
  lanes.template put<L>(d.sxy + n, sxy * E(0.1));
  lanes.template put<L>(d.sxz + n, sxz * E(0.1));
  lanes.template put<L>(d.syz + n, syz * E(0.1));
}
// velocity_lanes on a run of one pattern of dead neighbours (t's), L nodes at a time.
template <bool AllPlus, class Node>
RBCFLOW_INLINE void velocity_block_run(const In f, const DerivedView<real> d, const FdRow& t,
                                       std::size_t row, int x0, int x1, Node&& node) {
  constexpr int L = kDerivativeLanes;
  auto lanes = [&](int x) __attribute__((always_inline)) {
    velocity_lanes<L, AllPlus>(f, d, t, row, x, AllLanes{});
  };
  vector_run<L>(t, row, x0, x1, lanes, node);
}

// The viscous force of Eq. 15 (viscous_force_at, the same operations in the same order) on a
// run of a row with no dead neighbour, mu and S read from their block at the compile-time stride
// S (Derived::viscous_in): the 7 fields at constant offsets from one address a node. In blocks
// of up to kColumnBlock nodes: first the sums of the block's columns and the one beside each
// of its ends (viscous_column, on the nodes' own x, not x +- 1), into an array on the stack
// (6.2 KB in double, in L1); then each node's V from the columns on either side and its 4 faces.
constexpr int kColumnBlock = 128;
template <std::ptrdiff_t S, bool Bulk, class Node>
RBCFLOW_INLINE void viscous_block_run(const real* block, real* vxp, real* vyp, real* vzp,
                                      const FdRow& t, std::size_t row, int x0, int x1, Node&& node,
                                      lattice::fd_real h) {
  constexpr int L = kViscousLanes;
  using V = typename Lanes<L>::F;
  using E = lattice::fd_real;
  // The column's rows: the row's own, then the corners' (c_x = 1: at[I] is the row's x = 0
  // plus 1); the faces' rows along y and z.
  const std::size_t rows[5] = {row, t.at[7] - 1, t.at[10] - 1, t.at[11] - 1, t.at[14] - 1};
  const std::size_t faces[4] = {t.at[2], t.at[4], t.at[5], t.at[6]};
  constexpr int width = kColumnBlock + 2;  // the block's columns and the one beyond each end
  alignas(64) E sums[6][width];
  const int blocks = (x1 - x0 + kColumnBlock - 1) / kColumnBlock;
  const int size = (x1 - x0 + blocks - 1) / std::max(blocks, 1);
  for (int xa = x0; xa < x1; xa += size) {
    const int xb = std::min(xa + size, x1);
    if (xb - xa >= L) {  // else node by node (vector_run)
      // Columns xa - 1 .. xb at j = x - xa + 1; the last L again where they do not divide.
      auto columns = [&](int j) __attribute__((always_inline)) {
        const std::size_t x = std::size_t(xa - 1 + j);
        const ViscousColumn<V> c = viscous_column<V, Bulk>(
            [&](int k, int field) __attribute__((always_inline)) {
              const real* q = block + (rows[k] + x);
              asm("" : "+r"(q));
              V v;
              load<L, false>(v, q + field * S);
              return v;
            },
            h);
        std::memcpy(&sums[0][j], &c.px, sizeof(V));
        std::memcpy(&sums[1][j], &c.py, sizeof(V));
        std::memcpy(&sums[2][j], &c.pz, sizeof(V));
        std::memcpy(&sums[3][j], &c.qx, sizeof(V));
        std::memcpy(&sums[4][j], &c.qy, sizeof(V));
        std::memcpy(&sums[5][j], &c.qz, sizeof(V));
      };
      const int count = xb - xa + 2;
      int j = 0;
      for (; j + L <= count; j += L)
        columns(j);
      if (j < count) columns(count - L);
    }
    auto lanes = [&](int x) __attribute__((always_inline)) {
      const int j = x - xa;  // the column at x - 1; x + 1 is at j + 2
      V s[6][2];
      for (int a = 0; a < 6; ++a) {
        std::memcpy(&s[a][0], &sums[a][j], sizeof(V));
        std::memcpy(&s[a][1], &sums[a][j + 2], sizeof(V));
      }
      const std::array<V, 3> f = viscous_faces<V, Bulk>(
          [&](int k, int field) __attribute__((always_inline)) {
            const real* q = block + (faces[k] + std::size_t(x));
            asm("" : "+r"(q));
            V v;
            load<L, false>(v, q + field * S);
            return v;
          },
          h);
      const std::size_t n = row + std::size_t(x);
      store<L>(vxp + n, viscous_sum(s[0][1], s[0][0], s[3][1], s[3][0], f[0]));
      store<L>(vyp + n, viscous_sum(s[1][1], s[1][0], s[4][1], s[4][0], f[1]));
      store<L>(vzp + n, viscous_sum(s[2][1], s[2][0], s[5][1], s[5][0], f[2]));
    };
    vector_run<L>(t, row, xa, xb, lanes, node);
  }
}

// viscous_force_at's sums in short vectors at the L nodes from x of a row, the lanes of `lanes`,
// for the nodes next to dead ones, whose dead neighbours are the node itself, so that the bulk's
// columns do not hold: each neighbour's mu and S from its own address in the block (at the
// stride S), the same operations in the same order, so the same bits.
template <int L, std::ptrdiff_t S, bool Bulk, class Mask>
RBCFLOW_INLINE void viscous_lanes(const real* block, real* vxp, real* vyp, real* vzp,
                                  const FdRow& t, std::size_t row, int x, const Mask& lanes,
                                  lattice::fd_real h) {
  using V = typename Lanes<L>::F;
  const std::size_t n = row + std::size_t(x);
  V own[7] = {};  // the node's mu and S: a dead neighbour's stand-in (windows only)
  if constexpr (!std::is_same_v<Mask, AllLanes>)
    for (int field = 0; field < 7; ++field)
      load<L, false>(own[field], block + n + field * S);
  const real* q[Q];
  for_directions<1>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    q[I] = block + (t.at[I] + std::size_t(x));
    asm("" : "+r"(q[I]));
  });
  auto at = [&](int direction, int field) __attribute__((always_inline)) {
    V v;
    load<L, false>(v, q[direction] + field * S);
    return lanes.neighbour(direction, v, own[field]);
  };
  auto column = [&](auto side) __attribute__((always_inline)) {
    constexpr int Sx = decltype(side)::value;
    return viscous_column<V, Bulk>(
        [&](int k, int field)
            __attribute__((always_inline)) { return at(kColumnDirection<Sx>[k], field); },
        h);
  };
  const ViscousColumn<V> cp = column(std::integral_constant<int, 1>{});
  const ViscousColumn<V> cm = column(std::integral_constant<int, -1>{});
  const std::array<V, 3> f = viscous_faces<V, Bulk>(
      [&](int k, int field) __attribute__((always_inline)) { return at(kFaceDirection[k], field); },
      h);
  lanes.template put<L>(vxp + n, viscous_sum(cp.px, cm.px, cp.qx, cm.qx, f[0]));
  lanes.template put<L>(vyp + n, viscous_sum(cp.py, cm.py, cp.qy, cm.qy, f[1]));
  lanes.template put<L>(vzp + n, viscous_sum(cp.pz, cm.pz, cp.qz, cm.qz, f[2]));
}

}  // namespace

void compute_derivatives(const Box& box, const FluidParams& p, const Fields& fields,
                         Derived& derived) {
  const In f(fields);
  const DerivedView<real> d(derived);
  auto phi_node = [&](std::size_t n, auto&& nb) __attribute__((always_inline)) {
    phi_derivatives_at(p, f, d, n, nb);
  };
  auto velocity_node = [&](std::size_t n, auto&& nb) __attribute__((always_inline)) {
    velocity_derivatives_at(f, d, n, nb);
  };
  for_fd_nodes(
      box, StencilFields{f.phi}, phi_node,
      [&](std::size_t n) {  // as the reference leaves them: no neighbours summed
        const double phi = f.phi[n];
        d.gx[n] = d.gy[n] = d.gz[n] = 0.0;
        d.chem[n] = p0(p.phase, phi) - p.phase.kappa * phi * (-14.0 * phi / 5.0);
        d.mu[n] = viscosity(p, phi);
      },
      !derived.dead_derivatives,
      [&](std::size_t row, const FdRow& t, int x0, int x1, std::uint16_t)
          __attribute__((always_inline)) { phi_block_run(p, f, d, t, row, x0, x1, phi_node); },
      [&](std::size_t row, const FdRow& t, const Row::Window& w) __attribute__((always_inline)) {
        window_vectors<kDerivativeLanes>(
            w, [&](int x, const auto& lanes) __attribute__((always_inline)) {
              phi_lanes<kDerivativeLanes>(p, f, d, t, row, x, lanes);
            });
      });
  for_fd_nodes(
      box, StencilFields{f.ux, f.uy, f.uz}, velocity_node,
      [&](std::size_t n) { d.sxx[n] = d.syy[n] = d.szz[n] = d.sxy[n] = d.sxz[n] = d.syz[n] = 0.0; },
      !derived.dead_derivatives,
      [&](std::size_t row, const FdRow& t, int x0, int x1, std::uint16_t)
          __attribute__((always_inline)) {
            if (t.all_plus)
              velocity_block_run<true>(f, d, t, row, x0, x1, velocity_node);
            else
              velocity_block_run<false>(f, d, t, row, x0, x1, velocity_node);
          },
      [&](std::size_t row, const FdRow& t, const Row::Window& w) __attribute__((always_inline)) {
        window_vectors<kDerivativeLanes>(
            w, [&](int x, const auto& lanes) __attribute__((always_inline)) {
              if (t.all_plus)
                velocity_lanes<kDerivativeLanes, true>(f, d, t, row, x, lanes);
              else
                velocity_lanes<kDerivativeLanes, false>(f, d, t, row, x, lanes);
            });
      });
  derived.dead_derivatives = true;
}

namespace {

// compute_viscous_force, with Bulk its bulk viscous force too (h: zeta / 2).
template <bool Bulk>
void viscous_force_pass(const Box& box, Derived& derived, lattice::fd_real h) {
  const DerivedView<real> d(derived);
  auto node = [&](std::size_t n, auto&& nb) __attribute__((always_inline)) {
    viscous_force_at<Bulk>(d, n, nb, h);
  };
  auto dead = [&](std::size_t n) { d.vx[n] = d.vy[n] = d.vz[n] = 0.0; };
  const StencilFields in{d.mu, d.sxx, d.syy, d.szz, d.sxy, d.sxz, d.syz};
  if (derived.viscous_in.stride() == kBlockStride) {
    const real* block = derived.viscous_in.field(0);
    for_fd_nodes(
        box, in, node, dead, !derived.dead_viscous,
        [&](std::size_t row, const FdRow& t, int x0, int x1,
            std::uint16_t pattern) __attribute__((always_inline)) {
          if (pattern == 0) {
            viscous_block_run<kBlockStride, Bulk>(block, d.vx, d.vy, d.vz, t, row, x0, x1, node, h);
            return;
          }
          auto lanes = [&](int x) __attribute__((always_inline)) {
            viscous_lanes<kViscousLanes, kBlockStride, Bulk>(block, d.vx, d.vy, d.vz, t, row, x,
                                                             AllLanes{}, h);
          };
          vector_run<kViscousLanes>(t, row, x0, x1, lanes, node);
        },
        [&](std::size_t row, const FdRow& t, const Row::Window& w) __attribute__((always_inline)) {
          window_vectors<kViscousLanes>(
              w, [&](int x, const auto& lanes) __attribute__((always_inline)) {
                viscous_lanes<kViscousLanes, kBlockStride, Bulk>(block, d.vx, d.vy, d.vz, t, row, x,
                                                                 lanes, h);
              });
        });
  } else {  // the block packed (fields too large for kBlockStride, or the reservation refused)
    for_fd_nodes(box, in, node, dead, !derived.dead_viscous);
  }
  derived.dead_viscous = true;
}

}  // namespace

void compute_viscous_force(const Box& box, Derived& derived, double bulk_viscosity) {
  if (bulk_viscosity > 0)
    viscous_force_pass<true>(box, derived, lattice::fd_real(bulk_viscosity / 2));
  else
    viscous_force_pass<false>(box, derived, 0);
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
  // Strides known at compile time (nx up to 32, 64, 128, 256); a larger row takes its own.
  static constexpr int fixed_strides[] = {48, 80, 144, 272};
  int nx = 0, rows = 0, stride = 0;
  std::vector<double> data;  // [plane slot][row slot][f_0 .. f_14, g_0 .. g_14][x + pad]
  double* first = nullptr;   // data's first cache line boundary: where the layout begins
  int plane_z[3];            // the plane each slot holds (-1: none)
  // Row slots in y order: slot y - ya + 1 for the tile's row y (tile [ya, yb)), 0 for the row
  // below it, yb - ya + 1 for the row above, so that the row a direction pulls from is the
  // slot of the row's own minus c_y.
  int ya = 0;
  std::vector<int> row_y;   // the y of each row slot (-1: none, beyond a wall of the box)
  std::vector<int> row_cy;  // per row slot: 0, or the c_y of the only directions pulled from it
  // The tile's slot of the row in slot rs where a row beside the tile is a tile's row too
  // (periodic y, one tile of all the rows): copied from there, not computed again. Else -1.
  int copied_from(int rs) const {
    const int last = int(row_y.size()) - 1, y = row_y[std::size_t(rs)];
    return (rs == 0 || rs == last) && y >= ya && y < ya + last - 1 ? y - ya + 1 : -1;
  }

  // Every component's x = 0 on a cache line boundary, whatever nx: stores of a node's 30
  // populations split across lines otherwise (the pass at nx = 105 took 1.8 times as long as at
  // 104, docs/performance.md). One of the strides compute_row is compiled for where the row
  // fits one (the paper's nx = 105 takes 144): its 30 stores at constant offsets from one pointer.
  static int stride_for(int nx) {
    const int aligned = (nx + 2 * pad + pad - 1) / pad * pad;
    for (const int fixed : fixed_strides)
      if (aligned <= fixed) return fixed;
    return aligned;
  }
  void reset(const Box& box, int max_rows) {
    nx = box.nx;
    rows = max_rows;
    stride = stride_for(nx);
    data.resize(std::size_t(3) * rows * 2 * Q * std::size_t(stride) + pad);
    const auto misaligned = reinterpret_cast<std::uintptr_t>(data.data()) % (pad * sizeof(double));
    first =
        data.data() + (misaligned == 0 ? 0 : (pad * sizeof(double) - misaligned) / sizeof(double));
    row_y.reserve(std::size_t(max_rows));  // whichever tile this thread takes: no allocation
    row_cy.reserve(std::size_t(max_rows));
    for (int& z : plane_z)
      z = -1;
  }
  double* at(int plane, int row, int component) {
    return first + ((std::size_t(plane) * rows + row) * 2 * Q + component) * stride + pad;
  }
};

// fn(std::integral_constant<int, S>{}) for S the row stride when it is one of
// Populations::fixed_strides, else for S = 0 (the stride known at run time only).
template <class Fn>
RBCFLOW_INLINE void with_fixed_stride(int stride, Fn&& fn) {
  constexpr const int* fs = Populations::fixed_strides;
  switch (stride) {
    case fs[0]: fn(std::integral_constant<int, fs[0]>{}); break;
    case fs[1]: fn(std::integral_constant<int, fs[1]>{}); break;
    case fs[2]: fn(std::integral_constant<int, fs[2]>{}); break;
    case fs[3]: fn(std::integral_constant<int, fs[3]>{}); break;
    default: fn(std::integral_constant<int, 0>{});
  }
}

// The rows of tile [ya, yb) and the rows next to it that its rows pull from. The row beside it
// is pulled from along the c_y that points into the tile alone (its 5 directions computed),
// unless it is the row both below and above the tile (periodic y, ny = tile + 1: all 15), or a
// row of the tile too (periodic y, the tile all the rows: the tile's slot copied).
void tile_rows(const Box& box, int ya, int yb, Populations& pop) {
  const int last = yb - ya + 1;
  pop.ya = ya;
  pop.row_y.assign(std::size_t(last + 1), -1);
  pop.row_cy.assign(std::size_t(last + 1), 0);
  for (int y = ya; y < yb; ++y)
    pop.row_y[std::size_t(y - ya + 1)] = y;
  auto in_tile = [&](int y) { return y >= ya && y < yb; };
  if (!box.y.outside(ya, -1)) {
    const int y = box.y.neighbour(ya, -1);
    pop.row_y[0] = y;
    pop.row_cy[0] = in_tile(y) ? 0 : 1;
  }
  if (!box.y.outside(yb - 1, 1)) {
    const int y = box.y.neighbour(yb - 1, 1);
    pop.row_y[std::size_t(last)] = y;
    pop.row_cy[std::size_t(last)] = in_tile(y) || y == pop.row_y[0] ? 0 : -1;
    if (y == pop.row_y[0]) pop.row_cy[0] = 0;
  }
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

// The populations of the node row at `row` into base (Populations::at); only those along
// c_y = Cy unless Cy = 0: a row next to the tile is pulled from by the tile's row beside it
// alone, along the 5 directions that point from it into the tile.
// In 2 sweeps along the row, f and g of the faces (with the rest particle), then of the corners:
// one sweep for all 30 populations read 18 fields from memory and wrote 30 rows of the tile at
// once, more streams than the core keeps going (the pass 15-20 % slower on Zen 3,
// docs/performance.md, part 5 (12)); 4 sweeps, f and g apart, took collide 5-10 % longer on
// Zen 5 (part 5 (16)). The second sweep reads the row's fields from L1.
// (Function templates, not lambdas, in the loops: a closure there would not vectorise.)
// S: the stride of the components, when it is one of Populations::fixed_strides (0: `stride`).
// With a stride the compiler does not know, each of the 30 components took a pointer of its
// own, most of them reloaded from the stack for every store (docs/performance.md, part 5 (11)).
// Not inlined: GCC's choice to inline some of them into collide_and_stream changed with the
// code around them, and where it did the pass ran 1.8x slower (part 5 (13)).
// The faces' sweep, the first to read the row's fields, goes a cache line of nodes at a time and
// first prefetches into L1 the line kSweepPrefetchLines further of each of the 15 fields its
// rows of Cy = 0 read (the other 3 are compute_row's): its loads had waited on the L3 and memory,
// which the hardware's prefetcher, following 15 streams, kept too few lines ahead. Collide
// 0.83-0.90 of its time at 128 x 64 x 64 and in the paper's pipe, 2 threads; the fluid step
// 0.92-0.94 on 1 and 2 threads (paired runs; 2 lines ahead 0.89, 16 0.89, 32 0.91-0.96:
// docs/performance.md, part 5 (21)).
constexpr int kSweepPrefetchLines = 8;
template <int Cy, int S, int Part>
__attribute__((noinline)) void sweep_row(const Box& box, const StreamConstants& k, const In f,
                                         const DerivedView<const real> d, std::size_t row,
                                         double* base, std::size_t stride) {
  if constexpr (S > 0) stride = S;
  if constexpr ((Part & kPartFaces) != 0) {
    const real* const fields[] = {f.phi,  f.p,   f.ux,  f.uy,  f.uz, d.gx, d.gy, d.gz,
                                  d.chem, d.sxx, d.syy, d.szz, d.vx, d.vy, d.vz};
    constexpr std::size_t ahead = std::size_t(kSweepPrefetchLines) * kRowAlign;
    for (int x0 = 0; x0 < box.nx; x0 += kRowAlign) {
      // Into the next row near a row's end; at the box's last row, not past the field's end.
      const std::size_t m = std::min(row + std::size_t(x0) + ahead, box.size() - 1);
      for (const real* q : fields)
        __builtin_prefetch(q + m, 0, 3);
      const int x1 = std::min(box.nx, x0 + kRowAlign);
#pragma omp simd
      for (int x = x0; x < x1; ++x)
        store_populations<Cy, Part>(k, load_node(f, d, row + std::size_t(x)), base + x, stride);
    }
  } else {
#pragma omp simd
    for (int x = 0; x < box.nx; ++x)
      store_populations<Cy, Part>(k, load_node(f, d, row + std::size_t(x)), base + x, stride);
  }
}
template <int Cy, int S>
void compute_row(const Box& box, const StreamConstants& k, const In f,
                 const DerivedView<const real> d, std::size_t row, double* base,
                 std::size_t stride) {
  // The fields that only the corners' sweep reads, fetched while the faces' sweep runs: they
  // came from memory at the corners' sweep's first loads (docs/performance.md, part 5 (20)).
  const real* const corners_only[] = {d.sxy, d.sxz, d.syz};
  prefetch_row(corners_only, 3, row, box.nx);
  sweep_row<Cy, S, kPartF | kPartG | kPartFaces>(box, k, f, d, row, base, stride);
  sweep_row<Cy, S, kPartF | kPartG | kPartCorners>(box, k, f, d, row, base, stride);
}
template <int S>
void compute_row(int cy, const Box& box, const StreamConstants& k, const In f,
                 const DerivedView<const real> d, std::size_t row, double* base,
                 std::size_t stride) {
  switch (cy) {
    case 1: compute_row<1, S>(box, k, f, d, row, base, stride); break;
    case -1: compute_row<-1, S>(box, k, f, d, row, base, stride); break;
    default: compute_row<0, S>(box, k, f, d, row, base, stride);
  }
}

// The populations of every row slot of plane z into plane slot ps.
void compute_plane(const Box& box, const StreamConstants& k, const In f,
                   const DerivedView<const real> d, int z, int ps, Populations& pop) {
  for (int rs = 0; rs < int(pop.row_y.size()); ++rs) {
    // Beyond a wall of the box, or a copy of a tile's row (below).
    if (pop.row_y[std::size_t(rs)] < 0 || pop.copied_from(rs) >= 0) continue;
    const Row& r = box.row(pop.row_y[std::size_t(rs)], z);
    const std::size_t row = box.index(0, pop.row_y[std::size_t(rs)], z);
    // All dead: nothing pulls from it. (A slab's Row holds its own planes only; a ghost plane's
    // node, from the next slab, can carry flow where all of them are dead.)
    if (r.all_dead() &&
        (!box.slab.split() || (box.is_dead(row) && box.is_dead(row + std::size_t(box.nx - 1)))))
      continue;
    double* const base = pop.at(ps, rs, 0);
    const std::size_t stride = std::size_t(pop.stride);
    const int cy = pop.row_cy[std::size_t(rs)];
    with_fixed_stride(pop.stride, [&](auto fixed) {
      compute_row<decltype(fixed)::value>(cy, box, k, f, d, row, base, stride);
    });
    if (!box.slab.split()) wrap_columns(pop, base, k.pressure_drop);
  }
  // A slot's 2 Q components with their columns beyond the row's ends are one block.
  const std::size_t block = 2 * std::size_t(Q) * std::size_t(pop.stride);
  for (int rs = 0; rs < int(pop.row_y.size()); ++rs)
    if (const int from = pop.copied_from(rs); from >= 0)
      std::copy_n(pop.at(ps, from, 0) - Populations::pad, block,
                  pop.at(ps, rs, 0) - Populations::pad);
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

// The moments of the node x of a row from the 15 populations that arrive there (Eqs. 5-9),
// summed in registers in direction order: src(I) the address of the population f_I that
// arrives (g_I at gs after it), body(I) the body force g_I gains.
template <bool Body, class Src, class BodyOf>
RBCFLOW_INLINE void pull_node(const Out next, std::size_t n, std::ptrdiff_t gs, Src&& src,
                              BodyOf&& body, std::uint64_t key, std::uint64_t seed) {
  double phi = 0.0, p = 0.0, ux = 0.0, uy = 0.0, uz = 0.0;
  for_directions<0>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    const double* const q = src(ic);
    phi += q[0];
    double g = q[gs];
    if constexpr (Body) g += body(ic);
    p += g;
    add_c<lattice::cx[I]>(ux, g);
    add_c<lattice::cy[I]>(uy, g);
    add_c<lattice::cz[I]>(uz, g);
  });
  if constexpr (kStochasticPhi) phi = round_stochastic(phi, key, seed);  // exact in float
  next.phi[n] = real(phi);
  next.p[n] = real(p * (1.0 / 3.0));
  next.ux[n] = real(ux);
  next.uy[n] = real(uy);
  next.uz[n] = real(uz);
}

// 4 lanes (256 bits) for collide's pull: 2-3 % faster than 8 on Zen 5, its loads all unaligned.
// In single precision with AVX-512, 8 (its 5 stores 256 bits of float each): collide 3-9 %
// shorter there (docs/performance.md, part 5 (24)); as kViscousLanes, only what was measured.
#if defined(RBCFLOW_SINGLE) && defined(__AVX512F__)
constexpr int kPullLanes = 8;
#else
constexpr int kPullLanes = 4;
#endif
// pull_node at the L nodes from n in explicit short vectors, the lanes of `lanes` (AllLanes,
// WindowLanes): src(ic, f, g) loads the populations f_I and g_I that arrive, body(ic) the body
// force g_I gains. The same sums in the same order, so the same bits.
template <int L, bool Body, class Src, class BodyOf, class Mask>
RBCFLOW_INLINE void pull_lanes(const Out next, std::size_t n, Src&& src, BodyOf&& body,
                               const Mask& lanes, std::uint64_t key, std::uint64_t seed) {
  using V = typename Lanes<L>::D;
  V phi = {}, p = {}, ux = {}, uy = {}, uz = {};
  for_directions<0>([&](auto ic) __attribute__((always_inline)) {
    constexpr int I = decltype(ic)::value;
    V f, g;
    src(ic, f, g);
    phi += f;
    if constexpr (Body) g += body(ic);
    p += g;
    add_c<lattice::cx[I]>(ux, g);
    add_c<lattice::cy[I]>(uy, g);
    add_c<lattice::cz[I]>(uz, g);
  });
  if constexpr (kStochasticPhi) {  // pull_node's, lane by lane: exact in float
    typename Lanes<L>::K keys;
    for (int i = 0; i < L; ++i)
      keys[i] = key + std::uint64_t(i);
    phi = round_stochastic(phi, keys, seed);
  }
  lanes.template put<L>(next.phi + n, phi);
  lanes.template put<L>(next.p + n, p * (1.0 / 3.0));
  lanes.template put<L>(next.ux + n, ux);
  lanes.template put<L>(next.uy + n, uy);
  lanes.template put<L>(next.uz + n, uz);
}
// The pull of a run with no dead neighbour in a row away from the walls of the box, none of its
// populations bounced back, at a stride S known at compile time: the sources of direction I lie
// at a constant offset, (2 Q (-c_y) + I) S - c_x, from the row's own slot in plane z - c_z
// (own[1 - c_z]). In explicit short vectors, the 3 addresses through an empty asm, so that the
// loop holds them and the index alone: GCC's own loop formed the 30 addresses as induction
// variables of their own, kept in vector registers and moved back for every load. The same
// sums in the same order as pull_bulk's (pull_node), so the same bits.
template <int S, bool Body>
RBCFLOW_INLINE void pull_interior(const StreamConstants& k, const Out next, std::size_t row, int x0,
                                  int x1, const double* const (&own)[3], std::uint64_t rk) {
  constexpr int L = kPullLanes;
  using V = typename Lanes<L>::D;
  constexpr std::ptrdiff_t gs = std::ptrdiff_t(Q) * S;
  auto offset = [](auto ic) constexpr {
    constexpr int I = decltype(ic)::value;
    return (2 * std::ptrdiff_t(Q) * -lattice::cy[I] + I) * S - lattice::cx[I];
  };
  auto lanes = [&](int x) __attribute__((always_inline)) {
    const double* b0 = own[0] + x;
    const double* b1 = own[1] + x;
    const double* b2 = own[2] + x;
    asm("" : "+r"(b0), "+r"(b1), "+r"(b2));
    pull_lanes<L, Body>(
        next, row + std::size_t(x),
        [&](auto ic, V& f, V& g) __attribute__((always_inline)) {
          constexpr int cz = lattice::cz[decltype(ic)::value];
          const double* const q = (cz == 1 ? b0 : (cz == 0 ? b1 : b2)) + offset(ic);
          std::memcpy(&f, q, sizeof f);
          std::memcpy(&g, q + gs, sizeof g);
        },
        [&](auto ic) __attribute__((always_inline)) { return k.cb[decltype(ic)::value]; },
        AllLanes{}, rk + std::uint64_t(x), k.seed);
  };
  in_vectors<L>(
      x0, x1, lanes, [&](int x) __attribute__((always_inline)) {
        pull_node<Body>(
            next, row + std::size_t(x), gs,
            [&](auto ic) __attribute__((always_inline)) {
              constexpr int cz = lattice::cz[decltype(ic)::value];
              return own[1 - cz] + (offset(ic) + x);
            },
            [&](auto ic) __attribute__((always_inline)) { return k.cb[decltype(ic)::value]; },
            rk + std::uint64_t(x), k.seed);
      });
}

// Per direction, where the arrivals of the nodes of row (y, z) whose dead neighbours are `dead`
// come from (pf[i] + x, and g at gs after it) and the body force they gain.
RBCFLOW_INLINE void pull_sources(const Box& box, const StreamConstants& k, int y, int z,
                                 std::uint16_t dead, const std::array<int, 3>& planes,
                                 Populations& pop, const double* (&pf)[Q], double (&body)[Q]) {
  const int own = y - pop.ya + 1;
  for (int i = 0; i < Q; ++i) {
    const int cx = lattice::cx[i], cy = lattice::cy[i], cz = lattice::cz[i];
    // Half-way bounce-back at a wall of the box or from a dead node (its source x - c_i is the
    // neighbour along c_opposite, bit `opposite` of `dead`): the population that left this node
    // along -c_i, without body force (model.md §3).
    const bool wall = box.y.outside(y, -cy) || box.z.outside(z, -cz) ||
                      ((dead >> lattice::opposite[i]) & 1u) != 0;
    if (wall) {
      pf[i] = pop.at(planes[1], own, lattice::opposite[i]);
      body[i] = 0.0;
    } else {
      pf[i] = pop.at(planes[std::size_t(1 - cz)], own - cy, i) - cx;
      body[i] = k.cb[i];
    }
  }
}

// The nodes [x0, x1) of row (y, z), dead: their pattern of dead neighbours: the moments of the
// 15 populations pulled from pop (Eqs. 5-9), summed in registers in direction order and stored
// once. Across the periodic x boundary of a whole box the pull reads the wrap columns.
// g_I lies Q strides after f_I wherever f_I is pulled from (bounced back or not), so one address
// a direction serves both (15 addresses where there were 30, most of them reloaded from the
// stack). Body: some direction has a body force (without one, adding its zeros cost 15 loads
// and 15 additions for every 4 nodes). Not inlined, and at the stride known at run time only:
// these rows (at the walls of the box and of the pipe) are few, and a copy for each
// compile-time stride doubled the sanitised build's compile time.
template <bool Body>
__attribute__((noinline)) void pull_general(const Box& box, const StreamConstants& k,
                                            const Out next, std::size_t row, int y, int z, int x0,
                                            int x1, std::uint16_t dead,
                                            const std::array<int, 3>& planes, Populations& pop) {
  const std::ptrdiff_t gs = std::ptrdiff_t(Q) * pop.stride;
  const double* pf[Q];
  double body[Q];
  pull_sources(box, k, y, z, dead, planes, pop, pf, body);
  const std::uint64_t rk = k.row_key(y, z);
  // In explicit short vectors, each direction's address through an empty asm: GCC's
  // vectorised loop over pull_node kept the 15 addresses as induction variables, moved between
  // registers for every load (docs/performance.md, part 5 (23)).
  constexpr int L = kPullLanes;
  using V = typename Lanes<L>::D;
  auto lanes = [&](int x) __attribute__((always_inline)) {
    pull_lanes<L, Body>(
        next, row + std::size_t(x),
        [&](auto ic, V& f, V& g) __attribute__((always_inline)) {
          const double* q = pf[decltype(ic)::value] + x;
          asm("" : "+r"(q));
          std::memcpy(&f, q, sizeof f);
          std::memcpy(&g, q + gs, sizeof g);
        },
        [&](auto ic) __attribute__((always_inline)) { return body[decltype(ic)::value]; },
        AllLanes{}, rk + std::uint64_t(x), k.seed);
  };
  in_vectors<L>(
      x0, x1, lanes, [&](int x) __attribute__((always_inline)) {
        pull_node<Body>(
            next, row + std::size_t(x),
            gs, [&](auto ic) __attribute__((always_inline)) { return pf[decltype(ic)::value] + x; },
            [&](auto ic) __attribute__((always_inline)) { return body[decltype(ic)::value]; },
            rk + std::uint64_t(x), k.seed);
      });
}

// pull_general, or pull_interior for a run with no dead neighbour in a row away from the walls
// of the box at a stride S known at compile time (Populations::fixed_strides; 0: none).
template <int S, bool Body>
RBCFLOW_INLINE void pull_bulk(const Box& box, const StreamConstants& k, const Out next,
                              std::size_t row, int y, int z, int x0, int x1, std::uint16_t dead,
                              const std::array<int, 3>& planes, Populations& pop) {
  if constexpr (S > 0) {
    if (dead == 0 && !box.y.outside(y, 1) && !box.y.outside(y, -1) && !box.z.outside(z, 1) &&
        !box.z.outside(z, -1)) {
      const int own = y - pop.ya + 1;
      const double* const slots[3] = {pop.at(planes[0], own, 0), pop.at(planes[1], own, 0),
                                      pop.at(planes[2], own, 0)};
      pull_interior<S, Body>(k, next, row, x0, x1, slots, k.row_key(y, z));
      return;
    }
  }
  pull_general<Body>(box, k, next, row, y, z, x0, x1, dead, planes, pop);
}

// The pull of a window of row (y, z) (Row::windows), lane by lane: a direction's arrival comes
// from where it comes for a node with no dead neighbour, or is bounced back where the lane's
// source along it is dead (its pattern's bit `opposite`), as pull_sources gives for a run of
// that pattern; the same sums in the same order. (At the stride known at run time, as
// pull_general.)
template <bool Body>
void pull_window(const Box& box, const StreamConstants& k, const Out next, std::size_t row, int y,
                 int z, const Row::Window& w, const std::array<int, 3>& planes, Populations& pop) {
  const std::ptrdiff_t gs = std::ptrdiff_t(Q) * pop.stride;
  const double* pf[Q];
  double body[Q];
  pull_sources(box, k, y, z, 0, planes, pop, pf, body);
  const double* back[Q];  // bounced back: the population that left the node along -c_i
  for (int i = 0; i < Q; ++i)
    back[i] = pop.at(planes[1], y - pop.ya + 1, lattice::opposite[i]);
  const std::uint64_t rk = k.row_key(y, z);
  constexpr int L = kPullLanes;
  using V = typename Lanes<L>::D;
  window_vectors<L>(
      w, [&](int x, const auto& lanes) __attribute__((always_inline)) {
        pull_lanes<L, Body>(
            next, row + std::size_t(x),
            [&](auto ic, V& f, V& g) __attribute__((always_inline)) {
              constexpr int I = decltype(ic)::value;
              const double* q = pf[I] + x;
              asm("" : "+r"(q));
              std::memcpy(&f, q, sizeof f);
              std::memcpy(&g, q + gs, sizeof g);
              // The rest particle stays (no source to bounce; bit 0 marks the lanes not in
              // the window, not a dead neighbour).
              if constexpr (I == 0) return;
              const double* b = back[I] + x;
              asm("" : "+r"(b));
              V fb, gb;
              std::memcpy(&fb, b, sizeof fb);
              std::memcpy(&gb, b + gs, sizeof gb);
              f = lanes.neighbour(lattice::opposite[I], f, fb);
              g = lanes.neighbour(lattice::opposite[I], g, gb);
            },
            [&](auto ic) __attribute__((always_inline)) {
              constexpr int I = decltype(ic)::value;
              // body - 0, not 0 + body: the lanes take the body force's bits, a -0 too, as
              // pull_node's scalar does.
              const V gain = body[I] - V{};
              if constexpr (I == 0) return gain;
              return lanes.neighbour(lattice::opposite[I], gain, V{});
            },
            lanes, rk + std::uint64_t(x), k.seed);
      });
}

// pull_bulk at the row stride's compile-time value.
template <bool Body>
void pull_run(const Box& box, const StreamConstants& k, const Out next, std::size_t row, int y,
              int z, int x0, int x1, std::uint16_t dead, const std::array<int, 3>& planes,
              Populations& pop) {
  with_fixed_stride(pop.stride, [&](auto fixed) {
    pull_bulk<decltype(fixed)::value, Body>(box, k, next, row, y, z, x0, x1, dead, planes, pop);
  });
}
// pull_window for every window of the row.
template <bool Body>
void pull_windows(const Box& box, const StreamConstants& k, const Out next, std::size_t row, int y,
                  int z, const std::vector<Row::Window>& windows, const std::array<int, 3>& planes,
                  Populations& pop) {
  for (const Row::Window& w : windows)
    pull_window<Body>(box, k, next, row, y, z, w, planes, pop);
}

}  // namespace

// Tiles of rows along y, swept along z: 3 planes of a tile's populations (240 bytes a node, the
// tile's rows and the 2 beside it) in at most 2.5 MB, more than a core's L2 (1 MiB on Zen 5,
// 512 KiB on Zen 3), so that they are in L2 and L3: tiles of up to 22 rows at nx <= 128, 14
// and 16 at the paper's size and the bench's (1.7 and 1.9 MB). Where the 3 planes fitted L2
// (tiles of 7 rows at nx = 105 and 128 with 1 MB) collide took 14-20 % longer on Zen 5
// (docs/performance.md, part 5 (16)): each tile also computes the 2 rows beside it, a third
// more rows at 7.
// The tiles do not depend on the number of threads: the rows beside a tile are computed by
// compute_row's 5-direction form, whose rounding may differ from the whole row's (FMAs
// contracted otherwise), so that their places must not move with the threads. (An even number
// of them where one tile does not hold the plane: from when 2 threads shared the tiles, before
// they shared the planes, docs/performance.md, part 5 (30); kept, as the tiles set the bits.)
Tiles collide_tiles(const Box& box) {
  constexpr double cache = 2.5e6;
  const int most =
      std::max(int(cache / (3 * 2 * Q * 8.0 * Populations::stride_for(box.nx))) - 2, 2);
  return Tiles(box.ny, most, box.ny > most ? 2 : 1);
}

void collide_and_stream(const Box& box, const FluidParams& p, const Fields& fields,
                        const Derived& derived, Fields& next_fields, std::uint64_t step) {
  const In f(fields);
  const DerivedView<const real> d(derived);
  const Out next(next_fields);
  StreamConstants k{p.phase.kappa, p.exact_pressure_moment ? 0.25 : 0.0, p.pressure_drop, {}};
  for (int i = 0; i < Q; ++i)
    k.cb[i] = 3.0 * lattice::E[i] *
              (lattice::cx[i] * p.body_force[0] + lattice::cy[i] * p.body_force[1] +
               lattice::cz[i] * p.body_force[2]);
  k.seed = rounding_seed(step);
  k.box = &box;
  const bool body = std::any_of(std::begin(k.cb), std::end(k.cb), [](double c) { return c != 0.0; });
  const Tiles tiles = collide_tiles(box);
  // A chunk of planes a thread (Blocks), as the finite-difference passes take them, where the
  // chunks are thick enough (collide_chunks).
  const Blocks blocks(tiles, collide_chunks(box.nz, tiles.count, omp_get_max_threads()));
#pragma omp parallel
  {
    static thread_local Populations pop;
    pop.reset(box, tiles.largest + 2);
    pop.row_y.clear();
    const ThreadShare share =
        thread_share(blocks.count(), omp_get_num_threads(), omp_get_thread_num());
    for (int b = share.begin; b < share.end; ++b) {
      const int t = blocks.tile(b), c = blocks.chunk(b);
      const int ya = tiles.begin(t), yb = tiles.end(t);
      tile_rows(box, ya, yb, pop);
      for (int z = blocks.chunks.begin(c); z < blocks.chunks.end(c); ++z) {
        const std::array<int, 3> planes = ensure_planes(box, k, f, d, z, pop);
        for (int y = ya; y < yb; ++y) {
          const std::size_t row = box.index(0, y, z);
          const Row& r = box.row(y, z);
          over_row(
              r, [&](int x0, int x1, std::uint16_t dead) __attribute__((always_inline)) {
                if (body)
                  pull_run<true>(box, k, next, row, y, z, x0, x1, dead, planes, pop);
                else
                  pull_run<false>(box, k, next, row, y, z, x0, x1, dead, planes, pop);
              });
          if (r.windows.empty()) continue;
          if (body)
            pull_windows<true>(box, k, next, row, y, z, r.windows, planes, pop);
          else
            pull_windows<false>(box, k, next, row, y, z, r.windows, planes, pop);
        }
      }
    }
  }
}

}  // namespace fluid::fast

#undef RBCFLOW_INLINE
