#pragma once
// Stability bound of the explicit viscous term (docs/validation.md, "Viscosity bound").

namespace fluid {

// Largest kinematic viscosity (lattice units) for which the linearised scheme of model.md §2 has
// no growing Fourier mode, found by a von Neumann analysis over all wave vectors
// (scripts/von_neumann.py gives 0.728553) and checked by tests/fluid/test_stability.cpp.
inline constexpr double max_stable_viscosity = 0.7285;

}  // namespace fluid
