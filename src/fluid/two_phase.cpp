#include "fluid/two_phase.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lattice/d3q15.hpp"

namespace fluid {

using lattice::cx;
using lattice::cy;
using lattice::cz;
using lattice::Q;

Fluid::Fluid(const Box& b, const FluidParams& p)
    : box(b), params(p), now(b.size()), next(b.size()), d(b.size()) {
  std::fill(now.phi.begin(), now.phi.end(), p.coexistence.phi_min);
}

double viscosity(const FluidParams& p, double phi) {
  const Coexistence& c = p.coexistence;
  const double s = std::clamp((phi - c.phi_min) / (c.phi_max - c.phi_min), 0.0, 1.0);
  return p.mu_outer + (p.mu_inner - p.mu_outer) * s;
}

void compute_derivatives(const Box& box, const FluidParams& p, const Fields& f, Derived& d) {
  const double kappa = p.phase.kappa;
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < box.nz; ++z) {
    for (int y = 0; y < box.ny; ++y) {
      for (int x = 0; x < box.nx; ++x) {
        const std::size_t n = box.index(x, y, z);
        double sum_phi = 0, gpx = 0, gpy = 0, gpz = 0;
        double dux[3] = {0, 0, 0}, duy[3] = {0, 0, 0}, duz[3] = {0, 0, 0};  // d_b u_a
        for (int i = 1; i < Q; ++i) {
          const std::size_t m = box.index(box.wrap_x(x + cx[i]), box.y.neighbour(y, cy[i]),
                                          box.z.neighbour(z, cz[i]));
          const double s = box.y.sign(y, cy[i]) * box.z.sign(z, cz[i]);  // u is odd at walls
          const double ph = f.phi[m];
          sum_phi += ph;
          gpx += cx[i] * ph;
          gpy += cy[i] * ph;
          gpz += cz[i] * ph;
          const double c[3] = {double(cx[i]), double(cy[i]), double(cz[i])};
          for (int b = 0; b < 3; ++b) {
            dux[b] += c[b] * s * f.ux[m];
            duy[b] += c[b] * s * f.uy[m];
            duz[b] += c[b] * s * f.uz[m];
          }
        }
        // Eq. 15 (gradient) and Eq. 16 (Laplacian).
        gpx /= 10.0;
        gpy /= 10.0;
        gpz /= 10.0;
        for (int b = 0; b < 3; ++b) {
          dux[b] /= 10.0;
          duy[b] /= 10.0;
          duz[b] /= 10.0;
        }
        const double phi = f.phi[n];
        const double lap = (sum_phi - 14.0 * phi) / 5.0;
        const double grad2 = gpx * gpx + gpy * gpy + gpz * gpz;
        d.chem[n] = p0(p.phase, phi) - kappa * phi * lap - kappa / 6.0 * grad2;
        d.gx[n] = gpx;
        d.gy[n] = gpy;
        d.gz[n] = gpz;
        d.sxx[n] = 2.0 * dux[0];
        d.syy[n] = 2.0 * duy[1];
        d.szz[n] = 2.0 * duz[2];
        d.sxy[n] = dux[1] + duy[0];
        d.sxz[n] = dux[2] + duz[0];
        d.syz[n] = duy[2] + duz[1];
        d.mu[n] = viscosity(p, phi);
      }
    }
  }
}

void compute_viscous_force(const Box& box, Derived& d) {
  // The ghost of mu S beyond a wall is the mirror node's value (S is even where u is odd).
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < box.nz; ++z) {
    for (int y = 0; y < box.ny; ++y) {
      for (int x = 0; x < box.nx; ++x) {
        double vx = 0, vy = 0, vz = 0;
        for (int i = 1; i < Q; ++i) {
          const std::size_t m = box.index(box.wrap_x(x + cx[i]), box.y.neighbour(y, cy[i]),
                                          box.z.neighbour(z, cz[i]));
          const double mu = d.mu[m];
          // V_a = sum_b d_b (mu S_ab), Eq. 15 applied to mu S.
          vx += mu * (cx[i] * d.sxx[m] + cy[i] * d.sxy[m] + cz[i] * d.sxz[m]);
          vy += mu * (cx[i] * d.sxy[m] + cy[i] * d.syy[m] + cz[i] * d.syz[m]);
          vz += mu * (cx[i] * d.sxz[m] + cy[i] * d.syz[m] + cz[i] * d.szz[m]);
        }
        const std::size_t n = box.index(x, y, z);
        d.vx[n] = vx / 10.0;
        d.vy[n] = vy / 10.0;
        d.vz[n] = vz / 10.0;
      }
    }
  }
}

namespace {

// f^c_i and g^c_i of Eqs. 10-11 at node m for direction i.
struct Populations {
  double f, g;
};

inline Populations equilibrium(int i, std::size_t m, double kappa,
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
  return out;
}

}  // namespace

void collide_and_stream(const Box& box, const FluidParams& p, const Fields& f, const Derived& d,
                        Fields& next) {
  const double kappa = p.phase.kappa;
  const std::array<double, 3> force = p.body_force, no_force = {0.0, 0.0, 0.0};
  const double dp = p.pressure_drop;
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < box.nz; ++z) {
    for (int y = 0; y < box.ny; ++y) {
      for (int x = 0; x < box.nx; ++x) {
        const std::size_t n = box.index(x, y, z);
        double phi = 0, g0 = 0, gx = 0, gy = 0, gz = 0;
        for (int i = 0; i < Q; ++i) {
          // Eqs. 5-6 in pull form: the population arriving at x along c_i left x - c_i.
          double fi, gi;
          if (box.y.outside(y, -cy[i]) || box.z.outside(z, -cz[i])) {
            // Half-way bounce-back: it left this node along -c_i and came back reversed. It
            // carries its node's pressure and no body force, so that a body force acts on a wall
            // node exactly as the equivalent pressure gradient does (model.md §3).
            const Populations b = equilibrium(lattice::opposite[i], n, kappa, no_force, f, d);
            fi = b.f;
            gi = b.g;
          } else {
            const int xs = x - cx[i];
            const std::size_t m =
                box.index(box.wrap_x(xs), box.y.neighbour(y, -cy[i]), box.z.neighbour(z, -cz[i]));
            const Populations s = equilibrium(i, m, kappa, force, f, d);
            fi = s.f;
            gi = s.g;
            // Crossing the periodic x boundary: outlet -> inlet gains 3 E_i dp, back loses it.
            if (xs < 0) gi += 3.0 * lattice::E[i] * dp;
            if (xs >= box.nx) gi -= 3.0 * lattice::E[i] * dp;
          }
          phi += fi;         // Eq. 7
          g0 += gi;          // Eq. 8
          gx += cx[i] * gi;  // Eq. 9
          gy += cy[i] * gi;
          gz += cz[i] * gi;
        }
        next.phi[n] = phi;
        next.p[n] = g0 / 3.0;
        next.ux[n] = gx;
        next.uy[n] = gy;
        next.uz[n] = gz;
      }
    }
  }
}

void step(Fluid& fluid) {
  compute_derivatives(fluid.box, fluid.params, fluid.now, fluid.d);
  compute_viscous_force(fluid.box, fluid.d);
  collide_and_stream(fluid.box, fluid.params, fluid.now, fluid.d, fluid.next);
  std::swap(fluid.now, fluid.next);
}

double total_phi(const Fluid& fluid) {
  double s = 0;
#pragma omp parallel for reduction(+ : s) schedule(static)
  for (std::size_t n = 0; n < fluid.box.size(); ++n)
    s += fluid.now.phi[n];
  return s;
}

double flow_rate(const Fluid& fluid, int x) {
  double q = 0;
  for (int z = 0; z < fluid.box.nz; ++z)
    for (int y = 0; y < fluid.box.ny; ++y)
      q += fluid.now.ux[fluid.box.index(x, y, z)];
  return q;
}

double max_speed(const Fluid& fluid) {
  const Fields& f = fluid.now;
  double m = 0;
  bool finite = true;
#pragma omp parallel for reduction(max : m) reduction(&& : finite) schedule(static)
  for (std::size_t n = 0; n < fluid.box.size(); ++n) {
    const double u2 = f.ux[n] * f.ux[n] + f.uy[n] * f.uy[n] + f.uz[n] * f.uz[n];
    finite = finite && std::isfinite(u2) && std::isfinite(f.phi[n]) && std::isfinite(f.p[n]);
    m = std::max(m, u2);
  }
  return finite ? std::sqrt(m) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace fluid
