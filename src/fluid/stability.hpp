#pragma once
// Stability bound of the explicit viscous term (docs/validation.md, "Viscosity bound").

namespace fluid {

// Largest kinematic viscosity (lattice units) for which the linearised scheme of model.md §2 has
// no growing Fourier mode, found by a von Neumann analysis over all wave vectors
// (scripts/von_neumann.py gives 0.728553) and checked by tests/fluid/test_stability.cpp.
inline constexpr double max_stable_viscosity = 0.7285;

// Smallest viscosity for which the same analysis finds no growing mode with the exact pressure
// moment of the flux correction (FluidParams::exact_pressure_moment: g^c_1 -= tr S / 4): 1/12,
// where long sound waves along any axis stop being damped (scripts/von_neumann.py --rest-trace
// 0.25 gives 0.083333). Without it the scheme is stable down to 0.01 at least (the analysis's
// smallest). In pipes the wall's friction damps the waves a little more (measured: growth at
// 0.045, none at 0.06 in the paper's pipe and at half its size), but a wider pipe would be
// closer to the bound. The case parser holds the fluid that fills the pipe at the start to it;
// a cell's inside may be less viscous (the default case's 0.0377 runs steadily): the waves live
// in the fluid around it.
inline constexpr double min_viscosity_flux_correction = 1.0 / 12.0;

}  // namespace fluid
