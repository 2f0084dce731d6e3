#pragma once
// Inamuro's two-phase lattice kinetic scheme (Eqs. 5-16) in the distribution-free form of
// model.md §2: the populations f^c_i, g^c_i are functions of the macroscopic fields, so one
// step is  derivatives -> viscous force -> pull-stream of f^c, g^c -> new phi, p, u.
#include <array>
#include <cstdint>
#include <vector>

#include "fluid/exchange.hpp"
#include "fluid/grid.hpp"
#include "fluid/phase_field.hpp"
#include "fluid/tiles.hpp"

namespace fluid {

struct FluidParams {
  double mu_outer = 3.93e-2;   // mu_A at phi_min
  double mu_inner = 9.42e-3;   // mu_B at phi_max
  double pressure_drop = 0.0;  // Delta p across the periodic x boundary (model.md §3)
  std::array<double, 3> body_force = {0.0, 0.0, 0.0};
  PhaseFieldParams phase;
  Coexistence coexistence{0.011337, 0.097137};  // set from maxwell_construction(phase)
  // Off: Eq. 11 as written, whose trace term 3/4 E_i S_aa c c adds div u / 2 to sum_i g^c_i.
  // On: the rest population g^c_1 takes that back, so that sum_i g^c_i = 3p exactly (part of the
  // optional flux correction of a pipe, see fluid::WallForcing; docs/validation.md).
  bool exact_pressure_moment = false;
  // zeta of a bulk viscous force zeta grad(div u) added to V (add_bulk_viscous_force; 0: none,
  // the paper's scheme). The flux correction sets it below a viscosity of 1/12, where its exact
  // pressure moment would let long sound waves grow (fluid/stability.hpp).
  double bulk_viscosity = 0.0;
};

// Forces on some nodes and the viscosity of others, from the membranes (model.md §5): the
// force joins V in Eq. 11 (g^c_i gets 3 E_i c_i.(V + F)); the flagged nodes take the membrane's
// viscosity mu_M in place of the one from phi (the paper's delta_PiM).
struct NodeForces {
  std::vector<std::size_t> nodes;  // where the force acts
  std::vector<double> fx, fy, fz;  // per entry of nodes
  std::vector<std::size_t> flagged;
  double viscosity = 0.0;  // mu_M
};

// The three passes of a step. Two implementations with the same results to round-off:
// reference (two_phase.cpp: plain loops, one direction at a time, easy to check against the
// equations) and fast (kernel_fast.cpp: all directions of a node at once, unrolled, vectorised;
// the default). tests/fluid/test_kernel.cpp holds them together.
enum class Kernel { fast, reference };

// The fluid: box, current fields, the buffer of the next step and the derived fields.
struct Fluid {
  Box box;
  FluidParams params;
  Fields now, next;
  Derived d;
  NodeForces membrane;  // empty without cells
  Kernel kernel = Kernel::fast;
  Exchange* exchange = nullptr;  // a slab of a split box: fills the ghost planes (else nullptr)
  // Both buffers hold the dead nodes' state (phi and p as they were, u = 0), which no pass
  // changes: the fast collide then leaves dead nodes alone (step() sets this at its first call).
  bool dead_state_in_both = false;
  // Steps taken, which seeds phi's stochastic rounding in a single build (fluid/rounding.hpp):
  // a run sets it to its own step before each (app::time_step), so that a restart continues
  // with the same bits.
  std::uint64_t steps = 0;

  Fluid(const Box& b, const FluidParams& p);
};

// Viscosity from phi: mu_A + (mu_B - mu_A) clip((phi - phi_min)/(phi_max - phi_min), 0, 1).
// T: double, or a short vector of doubles (the fast kernel's bulk: the same operations; the
// clip's comparisons as std::clamp's, NaN and -0 included).
template <class T>
inline T viscosity_of(const FluidParams& p, T phi) {
  const Coexistence& c = p.coexistence;
  // A product with the reciprocal, which a loop computes once, not a division per node.
  const T v = (phi - c.phi_min) * (1.0 / (c.phi_max - c.phi_min));
  const T zero = T{}, one = zero + 1.0;
  const T s = v < zero ? zero : (one < v ? one : v);
  return p.mu_outer + (p.mu_inner - p.mu_outer) * s;
}
inline double viscosity(const FluidParams& p, double phi) { return viscosity_of<double>(p, phi); }

namespace reference {
// Eqs. 13-16: chem = p0 - kappa phi lap(phi) - kappa/6 |grad phi|^2, grad phi, S, mu.
void compute_derivatives(const Box& box, const FluidParams& p, const Fields& f, Derived& d);
// V_a = d_b (mu S_ab) by Eq. 15 (the explicit viscous term of Eq. 11).
void compute_viscous_force(const Box& box, Derived& d);
// Eqs. 5-11 with the box boundaries of model.md §3: next(x) = moments of f^c_i, g^c_i pulled
// from x - c_i (periodic x with the pressure jump, bounce-back or periodic y and z).
// step: the step's number, which seeds phi's stochastic rounding in a single build
// (fluid/rounding.hpp; in double phi is stored as it is).
void collide_and_stream(const Box& box, const FluidParams& p, const Fields& f, const Derived& d,
                        Fields& next, std::uint64_t step = 0);
}  // namespace reference
namespace fast {  // the same three passes, the same contracts, except that
void compute_derivatives(const Box& box, const FluidParams& p, const Fields& f, Derived& d);
// bulk_viscosity > 0: V holds add_bulk_viscous_force's term too, from the same neighbours'
// loads (mu S_ab + zeta / 2 tr(S) delta_ab in place of mu S_ab), not a pass of its own.
void compute_viscous_force(const Box& box, Derived& d, double bulk_viscosity = 0);
// collide leaves the dead nodes of next as they are: they must hold the dead state already
// (copy_dead_state; step() does this once, Fluid::dead_state_in_both).
void collide_and_stream(const Box& box, const FluidParams& p, const Fields& f, const Derived& d,
                        Fields& next, std::uint64_t step = 0);
// The tiles of rows that collide sweeps along z (in chunks of planes, collide_chunks): the same
// for any number of threads.
Tiles collide_tiles(const Box& box);
}  // namespace fast

// V_a += zeta d_a (div u) = zeta / 2 d_a (S_xx + S_yy + S_zz) by Eq. 15, S at a dead neighbour or
// beyond a wall the mirror node's, as compute_viscous_force takes it; a pass of its own, which
// step() runs after the reference kernel's viscous force only when zeta > 0
// (FluidParams::bulk_viscosity): the fast kernel folds the term into its viscous force, and
// this is its reference. It damps compression waves and adds nothing where the flow is
// divergence-free.
void add_bulk_viscous_force(const Box& box, double zeta, Derived& d);

// At every dead node: u = 0 in f, and next gets f's state (phi, p, u = 0), the state that the
// reference collide writes there each step and keeps.
void copy_dead_state(const Box& box, Fields& f, Fields& next);

// One full time step of the fluid: the three passes above of fluid.kernel (with fluid.membrane
// applied between them), then now <-> next. In a slab, the ghost planes of what each pass reads
// are exchanged before it.
void step(Fluid& fluid);

// Diagnostics.
// Diagnostics of a whole box (not a slab: see Exchange::gather).
double total_phi(const Box& box, const Fields& f);  // sum of phi over the box (conserved)
double flow_rate(const Box& box, const Fields& f, int x);  // sum of u_x over the section at x
double max_speed(const Box& box, const Fields& f);  // largest |u|; NaN if a field is not finite
inline double total_phi(const Fluid& fl) { return total_phi(fl.box, fl.now); }
inline double flow_rate(const Fluid& fl, int x) { return flow_rate(fl.box, fl.now, x); }
inline double max_speed(const Fluid& fl) { return max_speed(fl.box, fl.now); }

}  // namespace fluid
