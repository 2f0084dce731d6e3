#include "fluid/phase_field.hpp"

#include <cmath>
#include <stdexcept>

namespace fluid {


static double dp0(const PhaseFieldParams& pf, double phi) {
  const double d = 1.0 - pf.b * phi;
  return pf.temperature / (d * d) - 2.0 * pf.a * phi;
}

double chemical_potential(const PhaseFieldParams& pf, double phi) {
  // integral of p0'(phi)/phi: T [ln(phi/(1 - b phi)) + 1/(1 - b phi)] - 2 a phi
  const double d = 1.0 - pf.b * phi;
  return pf.temperature * (std::log(phi / d) + 1.0 / d) - 2.0 * pf.a * phi;
}

bool has_coexistence(const PhaseFieldParams& pf) {
  // p0' = 0 has two roots in (0, 1/b) iff T < T_c = 8 a / (27 b) (van der Waals critical point).
  return pf.a > 0 && pf.b > 0 && pf.temperature > 0 && pf.temperature < 8.0 * pf.a / (27.0 * pf.b);
}

namespace {

// Root of f on [lo, hi] by bisection; f(lo) and f(hi) must differ in sign.
template <class Fn>
double bisect(Fn f, double lo, double hi) {
  double flo = f(lo);
  for (int it = 0; it < 200 && hi - lo > 1e-16 * (1.0 + std::abs(hi)); ++it) {
    const double mid = 0.5 * (lo + hi);
    const double fm = f(mid);
    if ((fm < 0) == (flo < 0)) {
      lo = mid;
      flo = fm;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double interface_profile(const Coexistence& c, double d) {
  return 0.5 * (c.phi_max + c.phi_min) -
         0.5 * (c.phi_max - c.phi_min) * std::tanh(d / interface_half_width);
}

Coexistence maxwell_construction(const PhaseFieldParams& pf) {
  if (!has_coexistence(pf)) {
    throw std::domain_error("phase field: no two-phase region for these a, b, T");
  }
  // Spinodal points: p0'(phi) = 0, one on each side of the maximum of p0' in (0, 1/b).
  const double top = 1.0 / pf.b;
  const double phi_peak = bisect(
      [&](double f) {
        return -(2.0 * pf.temperature * pf.b / std::pow(1.0 - pf.b * f, 3) - 2.0 * pf.a);
      },
      1e-12, top * (1.0 - 1e-9));
  const double s1 = bisect([&](double f) { return dp0(pf, f); }, 1e-14, phi_peak);
  const double s2 = bisect([&](double f) { return dp0(pf, f); }, phi_peak, top * (1.0 - 1e-12));
  const double p_hi = p0(pf, s1);  // local maximum of p0
  const double p_lo = p0(pf, s2);  // local minimum of p0
  // For a pressure P between them, the outer roots of p0 = P; equal chemical potential fixes P.
  auto roots = [&](double P) {
    const double lo = bisect([&](double f) { return p0(pf, f) - P; }, 1e-14, s1);
    const double hi = bisect([&](double f) { return p0(pf, f) - P; }, s2, top * (1.0 - 1e-12));
    return Coexistence{lo, hi};
  };
  const double P = bisect(
      [&](double q) {
        const Coexistence c = roots(q);
        return chemical_potential(pf, c.phi_max) - chemical_potential(pf, c.phi_min);
      },
      std::max(p_lo, 0.0) + 1e-15, p_hi - 1e-15);
  return roots(P);
}

}  // namespace fluid
