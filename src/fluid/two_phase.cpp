#include "fluid/two_phase.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <span>
#include <vector>

#include "fluid/rounding.hpp"
#include "lattice/d3q15.hpp"

namespace fluid {

using lattice::cx;
using lattice::cy;
using lattice::cz;
using lattice::Q;

Fluid::Fluid(const Box& b, const FluidParams& p)
    : box(b), params(p), now(b.size()), next(b.size()), d(b.size()) {
  for (int z = 0; z < b.nz; ++z)  // the nodes; the rows' padding (Box::px) stays 0
    for (int y = 0; y < b.ny; ++y)
      std::fill_n(now.phi.begin() + std::ptrdiff_t(b.index(0, y, z)), b.nx,
                  real(p.coexistence.phi_min));
}

namespace {

// Calls fn(x, m, jump) for every node x of the run [a, b) of a row along x, with m = base +
// (x + sx wrapped periodically), sx in {-1, 0, 1}: a branch-free interior, then the node whose
// neighbour lies across the periodic x boundary, where jump = -sx (+1: the neighbour is the outlet
// seen from the inlet). base is the index of x = 0 in the neighbour row.
template <class Fn>
inline void along_run(int a, int b, int nx, std::size_t base, int sx, Fn&& fn) {
  const int x0 = std::max(a, sx < 0 ? 1 : 0), x1 = std::min(b, sx > 0 ? nx - 1 : nx);
#pragma omp simd
  for (int x = x0; x < x1; ++x)
    fn(x, base + std::size_t(x + sx), 0.0);
  if (sx < 0 && a == 0) fn(0, base + std::size_t(nx - 1), 1.0);
  if (sx > 0 && b == nx) fn(nx - 1, base, -1.0);
}

// `count` rows of nx sums, zeroed, in double whatever the fields' precision: the reference sums
// every node's terms in double in any build and rounds only what it stores (the oracle of the
// fast kernel, whose finite-difference passes sum in float in a single build: lattice/real.hpp).
// The calling thread's own, kept between calls.
double* row_sums(int count, int nx) {
  thread_local std::vector<double> sums;
  const std::size_t n = std::size_t(count) * std::size_t(nx);
  if (sums.size() < n) sums.resize(n);
  std::fill_n(sums.begin(), n, 0.0);
  return sums.data();
}

// Calls add(x, m, i) for every live node x of row (y, z) and every direction i = 1 .. Q - 1,
// with m the node Eq. 15 reads there: along the row's runs the neighbour (the mirror node beyond
// a box wall), at its edge nodes fd_neighbour's (a dead neighbour: the node itself). The viscous
// force and the bulk viscous force read mu S and tr S so.
template <class Add>
void for_each_fd_neighbour(const Box& box, int y, int z, Add&& add) {
  const Row& r = box.row(y, z);
  for (const auto& [a, b] : r.runs) {
    for (int i = 1; i < Q; ++i) {
      const std::size_t nb = box.index(0, box.y.neighbour(y, cy[i]), box.z.neighbour(z, cz[i]));
      along_run(a, b, box.nx, nb, cx[i], [&](int x, std::size_t m, double) { add(x, m, i); });
    }
  }
  for (int x : r.edge) {
    for (int i = 1; i < Q; ++i)
      add(x, fd_neighbour(box, x, y, z, i).m, i);
  }
}

}  // namespace

namespace reference {

void compute_derivatives(const Box& box, const FluidParams& p, const Fields& f, Derived& d) {
  const double kappa = p.phase.kappa;
  const int nx = box.nx;
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < box.nz; ++z) {
    for (int y = 0; y < box.ny; ++y) {
      const std::size_t row = box.index(0, y, z);
      double* const sum = row_sums(10, nx);  // sum of the 14 neighbours' phi, for Eq. 16
      double* const gx = sum + nx;
      double* const gy = gx + nx;
      double* const gz = gy + nx;
      double* const sxx = gz + nx;
      double* const syy = sxx + nx;
      double* const szz = syy + nx;
      double* const sxy = szz + nx;
      double* const sxz = sxy + nx;
      double* const syz = sxz + nx;
      // The neighbour m along c_i of node x, where u has the sign s.
      auto add = [&](int x, std::size_t m, double s, int i) {
        const double ex = cx[i], ey = cy[i], ez = cz[i];
        const double ph = f.phi[m], ux = s * f.ux[m], uy = s * f.uy[m], uz = s * f.uz[m];
        sum[x] += ph;
        gx[x] += ex * ph;  // Eq. 15 (times 10)
        gy[x] += ey * ph;
        gz[x] += ez * ph;
        sxx[x] += 2 * ex * ux;  // S_ab = d_b u_a + d_a u_b (times 10)
        syy[x] += 2 * ey * uy;
        szz[x] += 2 * ez * uz;
        sxy[x] += ey * ux + ex * uy;
        sxz[x] += ez * ux + ex * uz;
        syz[x] += ez * uy + ey * uz;
      };
      const Row& r = box.row(y, z);
      for (const auto& [a, b] : r.runs) {
        for (int i = 1; i < Q; ++i) {
          const double s = box.y.sign(y, cy[i]) * box.z.sign(z, cz[i]);  // u is odd at walls
          const std::size_t nb = box.index(0, box.y.neighbour(y, cy[i]), box.z.neighbour(z, cz[i]));
          along_run(a, b, nx, nb, cx[i], [&](int x, std::size_t m, double) { add(x, m, s, i); });
        }
      }
      for (int x : r.edge) {
        for (int i = 1; i < Q; ++i) {
          const Neighbour nb = fd_neighbour(box, x, y, z, i);
          add(x, nb.m, nb.sign, i);
        }
      }
      for (int x = 0; x < nx; ++x) {
        const std::size_t n = row + std::size_t(x);
        const double g[3] = {gx[x] / 10.0, gy[x] / 10.0, gz[x] / 10.0};
        d.gx[n] = real(g[0]);
        d.gy[n] = real(g[1]);
        d.gz[n] = real(g[2]);
        d.sxx[n] = real(sxx[x] / 10.0);
        d.syy[n] = real(syy[x] / 10.0);
        d.szz[n] = real(szz[x] / 10.0);
        d.sxy[n] = real(sxy[x] / 10.0);
        d.sxz[n] = real(sxz[x] / 10.0);
        d.syz[n] = real(syz[x] / 10.0);
        const double phi = f.phi[n];
        const double lap = (sum[x] - 14.0 * phi) / 5.0;  // Eq. 16
        const double grad2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
        // The scalar of Eq. 10: p0(phi) - kappa phi lap(phi) - kappa/6 |grad phi|^2.
        d.chem[n] = real(p0(p.phase, phi) - kappa * phi * lap - kappa / 6.0 * grad2);
        d.mu[n] = real(viscosity(p, phi));
      }
    }
  }
}

void compute_viscous_force(const Box& box, Derived& d) {
  // The ghost of mu S beyond a wall (or at a dead node) is the mirror node's value: S is even
  // where u is odd.
  const int nx = box.nx;
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < box.nz; ++z) {
    for (int y = 0; y < box.ny; ++y) {
      const std::size_t row = box.index(0, y, z);
      double* const vx = row_sums(3, nx);
      double* const vy = vx + nx;
      double* const vz = vy + nx;
      auto add = [&](int x, std::size_t m, int i) {
        const double ex = cx[i], ey = cy[i], ez = cz[i], mu = d.mu[m];
        // V_a = sum_b d_b (mu S_ab): Eq. 15 applied to mu S (times 10).
        vx[x] += mu * (ex * d.sxx[m] + ey * d.sxy[m] + ez * d.sxz[m]);
        vy[x] += mu * (ex * d.sxy[m] + ey * d.syy[m] + ez * d.syz[m]);
        vz[x] += mu * (ex * d.sxz[m] + ey * d.syz[m] + ez * d.szz[m]);
      };
      for_each_fd_neighbour(box, y, z, add);
      for (int x = 0; x < nx; ++x) {
        d.vx[row + x] = real(vx[x] / 10.0);
        d.vy[row + x] = real(vy[x] / 10.0);
        d.vz[row + x] = real(vz[x] / 10.0);
      }
    }
  }
}

namespace {

// f^c_i and g^c_i of Eqs. 10-11 at node m for direction i.
struct Populations {
  double f, g;
};

inline Populations equilibrium(int i, std::size_t m, double kappa, double rest_trace,
                               const std::array<double, 3>& force, const Fields& f,
                               const Derived& d) {
  const double ci[3] = {double(cx[i]), double(cy[i]), double(cz[i])};
  const double c2 = ci[0] * ci[0] + ci[1] * ci[1] + ci[2] * ci[2];
  const double phi = f.phi[m];
  const double u[3] = {f.ux[m], f.uy[m], f.uz[m]};
  const double cu = ci[0] * u[0] + ci[1] * u[1] + ci[2] * u[2];
  const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  const double cg = ci[0] * d.gx[m] + ci[1] * d.gy[m] + ci[2] * d.gz[m];
  const double gg = d.gx[m] * d.gx[m] + d.gy[m] * d.gy[m] + d.gz[m] * d.gz[m];
  // G_ab c_a c_b with G of Eq. 14.
  const double Gcc = 4.5 * cg * cg - 1.5 * gg * c2;
  // S_ab c_a c_b.
  const double Scc =
      d.sxx[m] * ci[0] * ci[0] + d.syy[m] * ci[1] * ci[1] + d.szz[m] * ci[2] * ci[2] +
      2.0 * (d.sxy[m] * ci[0] * ci[1] + d.sxz[m] * ci[0] * ci[2] + d.syz[m] * ci[1] * ci[2]);
  const double cF =
      ci[0] * (d.vx[m] + force[0]) + ci[1] * (d.vy[m] + force[1]) + ci[2] * (d.vz[m] + force[2]);
  const double E = lattice::E[i];
  Populations out;
  // Eq. 10.
  out.f = lattice::H[i] * phi + lattice::F[i] * d.chem[m] + 3.0 * E * phi * cu + E * kappa * Gcc;
  // Eq. 11.
  out.g = E * (3.0 * f.p[m] + 3.0 * cu - 1.5 * uu + 4.5 * cu * cu + 0.75 * Scc) + 3.0 * E * cF;
  if (i == 0) out.g -= rest_trace * (d.sxx[m] + d.syy[m] + d.szz[m]);  // S_aa = 2 div u
  return out;
}

}  // namespace

void collide_and_stream(const Box& box, const FluidParams& p, const Fields& f, const Derived& d,
                        Fields& next, std::uint64_t step) {
  const std::uint64_t seed = rounding_seed(step);
  const double kappa = p.phase.kappa;
  const double rest_trace = p.exact_pressure_moment ? 0.25 : 0.0;  // see FluidParams
  const std::array<double, 3> force = p.body_force, no_force = {0.0, 0.0, 0.0};
  const double dp = p.pressure_drop;
  const int nx = box.nx;
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < box.nz; ++z) {
    for (int y = 0; y < box.ny; ++y) {
      // One row along x at a time; each node sums its 15 arrivals in the order i = 0..14.
      const std::size_t row = box.index(0, y, z);
      double* const phi = row_sums(5, nx);  // Eq. 7
      double* const g0 = phi + nx;          // Eq. 8 (divided by 3 below)
      double* const gx = g0 + nx;           // Eq. 9
      double* const gy = gx + nx;
      double* const gz = gy + nx;
      // Adds the population f^c, g^c of direction `ie` at node m to node x as arrival along i.
      auto arrive = [&](int x, std::size_t m, int i, int ie, const std::array<double, 3>& fo,
                        double extra_g) {
        const Populations s = equilibrium(ie, m, kappa, rest_trace, fo, f, d);
        const double gi = s.g + extra_g;
        phi[x] += s.f;
        g0[x] += gi;
        gx[x] += cx[i] * gi;
        gy[x] += cy[i] * gi;
        gz[x] += cz[i] * gi;
      };
      // Half-way bounce-back: the population left node x along -c_i and came back reversed. It
      // carries its node's pressure and no body force, so that a body force acts on a wall node
      // exactly as the equivalent pressure gradient does (model.md §3).
      auto bounce = [&](int x, int i) {
        arrive(x, row + std::size_t(x), i, lattice::opposite[i], no_force, 0.0);
      };
      const Row& r = box.row(y, z);
      for (int i = 0; i < Q; ++i) {
        // Eqs. 5-6 in pull form: the population arriving at x along c_i left x - c_i.
        const bool wall = box.y.outside(y, -cy[i]) || box.z.outside(z, -cz[i]);
        const std::size_t src =
            box.index(0, box.y.neighbour(y, -cy[i]), box.z.neighbour(z, -cz[i]));
        // Crossing the periodic x boundary: outlet -> inlet gains 3 E_i dp, back loses it.
        const double jump_g = 3.0 * lattice::E[i] * dp;
        for (const std::pair<int, int>& run : r.runs) {
          const int a = run.first, b = run.second;  // (not bound: clang 14 cannot capture those)
          if (wall) {
#pragma omp simd
            for (int x = a; x < b; ++x)
              bounce(x, i);
          } else {
            along_run(a, b, nx, src, -cx[i], [&](int x, std::size_t m, double jump) {
              arrive(x, m, i, i, force, jump * jump_g);
            });
          }
        }
      }
      for (int x : r.edge) {
        for (int i = 0; i < Q; ++i) {
          const int xs = x - cx[i];
          const std::size_t m =
              box.index(box.wrap_x(xs), box.y.neighbour(y, -cy[i]), box.z.neighbour(z, -cz[i]));
          if (box.y.outside(y, -cy[i]) || box.z.outside(z, -cz[i]) || box.is_dead(m)) {
            bounce(x, i);
          } else {
            arrive(x, m, i, i, force,
                   (xs < 0 ? 1.0 : (xs >= nx ? -1.0 : 0.0)) * 3.0 * lattice::E[i] * dp);
          }
        }
      }
      for (int x = 0; x < nx; ++x) {
        const std::size_t n = row + std::size_t(x);
        if constexpr (kStochasticPhi) {  // fluid/rounding.hpp
          const std::uint64_t key = node_key(box.slab, nx, box.ny, x, y, z);
          next.phi[n] = real(round_stochastic(phi[x], key, seed));
        } else {
          next.phi[n] = real(phi[x]);
        }
        next.p[n] = real(g0[x] / 3.0);
        next.ux[n] = real(gx[x]);
        next.uy[n] = real(gy[x]);
        next.uz[n] = real(gz[x]);
      }
      for (int x : r.dead) {  // dead nodes keep their state (at rest)
        const std::size_t n = row + std::size_t(x);
        next.phi[n] = f.phi[n];
        next.p[n] = f.p[n];
        next.ux[n] = next.uy[n] = next.uz[n] = 0.0;
      }
    }
  }
}

}  // namespace reference

void add_bulk_viscous_force(const Box& box, double zeta, Derived& d) {
  const int nx = box.nx;
  const double h = zeta / 20.0;  // zeta / 2 of tr S, and Eq. 15's 1/10
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < box.nz; ++z) {
    for (int y = 0; y < box.ny; ++y) {
      const std::size_t row = box.index(0, y, z);
      double* const tx = row_sums(3, nx);
      double* const ty = tx + nx;
      double* const tz = ty + nx;
      auto add = [&](int x, std::size_t m, int i) {
        const double trace = double(d.sxx[m]) + double(d.syy[m]) + double(d.szz[m]);
        tx[x] += cx[i] * trace;
        ty[x] += cy[i] * trace;
        tz[x] += cz[i] * trace;
      };
      for_each_fd_neighbour(box, y, z, add);
      const Row& r = box.row(y, z);
      const auto update = [&](int x) {
        d.vx[row + x] = real(double(d.vx[row + x]) + h * tx[x]);
        d.vy[row + x] = real(double(d.vy[row + x]) + h * ty[x]);
        d.vz[row + x] = real(double(d.vz[row + x]) + h * tz[x]);
      };
      for (const auto& [a, b] : r.runs)  // the live nodes only: the dead keep their V
        for (int x = a; x < b; ++x)
          update(x);
      for (int x : r.edge)
        update(x);
    }
  }
}

namespace {

// The ghost planes of `fields` from the neighbouring slabs (nothing to do in a whole box).
void exchange_ghosts(Fluid& fl, std::initializer_list<real*> fields) {
  if (fl.exchange) fl.exchange->halo(fl.box, std::span<real* const>(fields.begin(), fields.size()));
}

// The pressure jump of the periodic x boundary (model.md §3) in a slab's ghost planes: seen from
// the inlet (global x = 0) the outlet's pressure is dp higher, seen from the outlet the inlet's
// lower; the pull then reads it as the whole box's streaming across the boundary does (3 E_i dp).
void add_pressure_jump(Fluid& fl) {
  const Box& b = fl.box;
  const double dp = fl.params.pressure_drop;
  if (!b.slab.split() || dp == 0.0) return;
  const bool inlet = b.slab.first == 0, outlet = b.slab.first + b.slab.count == b.slab.period;
  for (std::size_t yz = 0; yz < std::size_t(b.ny) * b.nz; ++yz) {
    real* row = fl.now.p.data() + std::size_t(b.px) * yz;
    if (inlet) row[0] = real(row[0] + dp);
    if (outlet) row[b.nx - 1] = real(row[b.nx - 1] - dp);
  }
}

}  // namespace

void step(Fluid& fluid) {
  const bool fast = fluid.kernel == Kernel::fast;
  const NodeForces& m = fluid.membrane;
  Derived& d = fluid.d;
  Fields& f = fluid.now;
  if (fast && !fluid.dead_state_in_both) {
    copy_dead_state(fluid.box, f, fluid.next);
    fluid.dead_state_in_both = true;
  }
  exchange_ghosts(fluid, {f.phi.data(), f.p.data(), f.ux.data(), f.uy.data(), f.uz.data()});
  add_pressure_jump(fluid);
  (fast ? fast::compute_derivatives : reference::compute_derivatives)(fluid.box, fluid.params,
                                                                      fluid.now, d);
  for (std::size_t n : m.flagged)
    d.mu[n] = m.viscosity;
  exchange_ghosts(fluid, {d.chem.data(), d.gx.data(), d.gy.data(), d.gz.data(), d.sxx.data(),
                          d.syy.data(), d.szz.data(), d.sxy.data(), d.sxz.data(), d.syz.data(),
                          d.mu.data()});
  if (fast) {
    fast::compute_viscous_force(fluid.box, d, fluid.params.bulk_viscosity);
  } else {
    reference::compute_viscous_force(fluid.box, d);
    if (fluid.params.bulk_viscosity > 0)
      add_bulk_viscous_force(fluid.box, fluid.params.bulk_viscosity, d);
  }
  for (std::size_t k = 0; k < m.nodes.size(); ++k) {
    d.vx[m.nodes[k]] += m.fx[k];
    d.vy[m.nodes[k]] += m.fy[k];
    d.vz[m.nodes[k]] += m.fz[k];
  }
  exchange_ghosts(fluid, {d.vx.data(), d.vy.data(), d.vz.data()});
  (fast ? fast::collide_and_stream : reference::collide_and_stream)(
      fluid.box, fluid.params, fluid.now, fluid.d, fluid.next, fluid.steps);
  std::swap(fluid.now, fluid.next);
  ++fluid.steps;
}

void copy_dead_state(const Box& box, Fields& f, Fields& next) {
  if (box.dead.empty()) return;
#pragma omp parallel for schedule(static)
  for (std::size_t n = 0; n < box.size(); ++n) {
    if (!box.dead[n]) continue;
    f.ux[n] = f.uy[n] = f.uz[n] = 0.0;
    next.phi[n] = f.phi[n];
    next.p[n] = f.p[n];
    next.ux[n] = next.uy[n] = next.uz[n] = 0.0;
  }
}

double total_phi(const Box& b, const Fields& f) {
  // One partial sum per plane z (its nodes in order, not the rows' padding), then the planes in
  // order: the same bits for any thread count.
  std::vector<double> partial(std::size_t(b.nz), 0.0);
#pragma omp parallel for schedule(static)
  for (int z = 0; z < b.nz; ++z) {
    double s = 0;
    for (int y = 0; y < b.ny; ++y) {
      const std::size_t row = b.index(0, y, z);
      for (std::size_t n = row; n < row + std::size_t(b.nx); ++n)
        s += f.phi[n];
    }
    partial[std::size_t(z)] = s;
  }
  double s = 0;
  for (double v : partial)
    s += v;
  return s;
}

double flow_rate(const Box& box, const Fields& f, int x) {
  double q = 0;
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      q += f.ux[box.index(x, y, z)];
  return q;
}

double max_speed(const Box& box, const Fields& f) {
  double m = 0;
  bool finite = true;
#pragma omp parallel for collapse(2) reduction(max : m) reduction(&& : finite) schedule(static)
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)  // the nodes, not the rows' padding
      for (std::size_t n = box.index(0, y, z); n < box.index(box.nx, y, z); ++n) {
        const double u2 = f.ux[n] * f.ux[n] + f.uy[n] * f.uy[n] + f.uz[n] * f.uz[n];
        finite = finite && std::isfinite(u2) && std::isfinite(f.phi[n]) && std::isfinite(f.p[n]);
        m = std::max(m, u2);
      }
  return finite ? std::sqrt(m) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace fluid
