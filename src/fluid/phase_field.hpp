#pragma once
// Inamuro's two-phase free energy: the pressure p0(phi) of Eq. 13, the coexisting order
// parameters from Maxwell's construction, and the viscosity as a function of phi (model.md §2).

namespace fluid {

struct PhaseFieldParams {
  double a = 1.0;
  double b = 6.7;
  double temperature = 3.5e-2;
  double kappa = 0.5;
};

struct Coexistence {
  double phi_min;  // outer fluid A (plasma)
  double phi_max;  // inner fluid B (cytoplasm)
};

// p0(phi) = phi T / (1 - b phi) - a phi^2 (Eq. 13); inline, for the fluid kernels' inner loops.
// T: double, or a short vector of doubles (the fast kernel's bulk: the same operations).
template <class T>
inline T p0_of(const PhaseFieldParams& pf, T phi) {
  return phi * pf.temperature / (1.0 - pf.b * phi) - pf.a * phi * phi;
}
inline double p0(const PhaseFieldParams& pf, double phi) { return p0_of<double>(pf, phi); }
// Chemical potential with d(mu)/d(phi) = p0'(phi) / phi (the equal-area rule in p against 1/phi).
double chemical_potential(const PhaseFieldParams& pf, double phi);

// True when a, b, T admit two coexisting phases (T below the critical temperature 0.2963 a / b).
bool has_coexistence(const PhaseFieldParams& pf);
// Equal pressure and equal chemical potential of the two phases (Maxwell construction).
// Requires has_coexistence(pf); throws std::domain_error otherwise.
Coexistence maxwell_construction(const PhaseFieldParams& pf);

// Half-width of the tanh profile phi(d) = mid - half tanh(d / w) used to start an interface;
// 1.4 is close to the relaxed profile of the default a, b, T, kappa (measured: a flat interface
// started with it keeps its plateaus within 0.1 % of phi_min and phi_max).
inline constexpr double interface_half_width = 1.4;
// phi at signed distance d from an interface (d < 0 on the inner side, phi -> phi_max).
double interface_profile(const Coexistence& c, double d);

}  // namespace fluid
