#pragma once
// The floating-point types of the fluid: real, that of its fields, double, or float in a build
// configured with -DRBCFLOW_SINGLE=ON (half the bytes per node); fd_real, that of the fast
// kernel's finite-difference sums over a node's 14 neighbours (Eqs. 13-16 and the viscous force),
// the fields' own. The rest of a node's arithmetic (collide and stream, Eqs. 5-11; chem and mu,
// the node's own functions of phi), the reference kernel's, the membrane, the wall's weights and
// forces, and every sum over the box stay in double. phi's store rounds stochastically in a
// single build (fluid/rounding.hpp): rounded to the nearest float its slow changes were lost and
// Sum phi wandered by up to 7e-5 in the paper's pipe.
//
// Why those sums may be float where the fields are: their terms are the stored values, and each
// sum is rounded to float where it is stored anyway; summed in float they are a few float ulps
// off the double sums (the Laplacian's taken as differences from the node, whose 14 values
// nearly cancel 14 phi: kernel_fast.cpp), and the two passes take 25-49 % less time than they
// did converting every neighbour's value to double (docs/performance.md, part 5 (25)). Collide
// stays in double: its outputs are the next state, and its populations formed in float (with
// E_i, F_i rounded to float, whose sums are then not exactly 1 and 0) put the straight pipe
// 20-40 times further off double's run, Sigma phi drifting faster (part 5 (25), tried); and g
// formed in float, even over exact weights, carries a float's rounding of p into u, its error
// growing with |p| / |u|: 2.4e-5 of u in the kernel tests' drop (p = 0.1), against 5e-7 asserted
// (part 5 (26), tried, and no faster with the tiles in double).
namespace lattice {
#ifdef RBCFLOW_SINGLE
using real = float;
#else
using real = double;
#endif
using fd_real = real;
}  // namespace lattice
