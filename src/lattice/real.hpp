#pragma once
// The floating-point type of the fluid's fields: double, or float in a build configured with
// -DRBCFLOW_SINGLE=ON (half the bytes per node). The arithmetic of a node, the membrane, the
// wall's weights and forces, and every sum over the box stay in double.
namespace lattice {
#ifdef RBCFLOW_SINGLE
using real = float;
#else
using real = double;
#endif
}  // namespace lattice
