#pragma once
// Stability bound of the explicit viscous term (docs/validation.md, "Viscosity bound").

namespace fluid {

// Largest kinematic viscosity (lattice units) for which the linearised scheme of model.md §2 has
// no growing Fourier mode, found by a von Neumann analysis over all wave vectors
// (scripts/von_neumann.py gives 0.728553) and checked by tests/fluid/test_stability.cpp.
inline constexpr double max_stable_viscosity = 0.7285;

// The flux correction's exact pressure moment (FluidParams::exact_pressure_moment: g^c_1 -= tr S
// / 4) takes from sound the damping the trace term of Eq. 11 gives it: by the same analysis
// (scripts/von_neumann.py --rest-trace 0.25) a long wave along an axis goes as
// 1 + (1/12 - mu - zeta/2) k^2 a step, with zeta a bulk viscosity (grad(div u) in V), so that
// without one it grows below mu = 1/12. Measured in pipes: growth at 0.045, none at 0.06 (the
// paper's mu_A = 0.0393 blew up in 2000 steps).
inline constexpr double min_viscosity_flux_correction = 1.0 / 12.0;

// The bulk viscosity the flux correction adds below 1/12: 3 (1/12 - mu), which damps the long
// waves at (1/12 - mu) / 2 k^2 a step (the paper's scheme: mu k^2) and is 0 from 1/12 up, so
// that runs there are the same as before it. The analysis finds no growing mode with it from
// mu = 0.001 to 1/12 (--bulk-rule). mu: the plasma's (io::filling_viscosity).
inline double flux_correction_bulk_viscosity(double mu) {
  return mu < min_viscosity_flux_correction ? 3.0 * (min_viscosity_flux_correction - mu) : 0.0;
}

}  // namespace fluid
