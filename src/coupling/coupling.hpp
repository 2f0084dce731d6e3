#pragma once
// The membranes in the fluid (paper Section 3.3, model.md §5): membrane forces spread to the
// lattice with trilinear weights, the fluid velocity interpolated at the vertices with the same
// weights, the vertices moved with it (Eq. 25), the membrane flags, and phi from the meshes.
#include <array>
#include <span>
#include <vector>

#include "fluid/two_phase.hpp"
#include "ibm/kernels.hpp"
#include "membrane/energy.hpp"
#include "membrane/mesh.hpp"
#include "membrane/vec3.hpp"

namespace coupling {

using membrane::Vec3;

// One cell: its mesh and reference state, and the vertices. x is not wrapped into the periodic
// box (a cell's centroid travels on along the pipe); the lattice sees x modulo nx.
struct Cell {
  membrane::Mesh mesh;
  membrane::Elasticity elasticity;
  std::vector<Vec3> x;
  std::vector<Vec3> force;     // F_j(t) = -dE/dX_j at x (Eq. 3)
  std::vector<Vec3> velocity;  // U_j(t), the fluid velocity at x (trilinear)
};

// The reference state is the shape x0 (Eq. 2).
Cell make_cell(membrane::Mesh mesh, std::vector<Vec3> x0, const membrane::Moduli& moduli);

// All cells of a run and the trilinear stencil of their vertices at the current step.
struct Membranes {
  std::vector<Cell> cells;
  double viscosity = 0.0;       // mu_M of the flagged nodes
  double velocity_alpha = 0.5;  // see interpolate_velocity
  bool conserve_volume = false;  // see conserve_volume
  ibm::Stencil stencil;         // every vertex of every cell, cell after cell
  std::vector<std::size_t> flagged;  // flagged_nodes of the vertices the stencil was built for
  long stencil_builds = 0;  // steps that built the stencil (the others updated its weights)
  // In a box split over ranks every rank holds all cells; the stencil holds the nodes of this
  // slab, and the interpolated velocities are summed over the ranks (the same on all of them).
  fluid::Exchange* exchange = nullptr;
  // Work arrays of the step (positions, forces and velocities of all vertices), kept so that
  // their storage is reused.
  std::vector<double> work_x[3], work_f[3], work_u[3], work_v[3];
  std::vector<Vec3> work_moved, work_gradient, work_change;
  // The last step's parts in seconds, each timed on the thread that ran it (rbcflow bench):
  // the forces (Eq. 3) and the stencil (its weights updated, or built) run side by side.
  struct Times {
    double forces = 0, stencil = 0, spread = 0, interpolation = 0, move = 0;
  };
  Times last_times;
};

// The work of a step's parts (Membranes::Times but the volume's correction) for the stencil the
// last step built, counted from their code, for rbcflow bench's bounds. As membrane::Work:
// flops as written, an FMA 2; load instructions, stores not counted.
struct CellWork {
  membrane::Work forces, stencil, spread, interpolation, move;
};
CellWork cell_work(const Membranes& m);

// Step 1 of model.md §5: F_j(t) at X(t) for every cell, spread to the 8 corners of the lattice
// cell holding each vertex (fluid.membrane: the force conserved exactly), and those corners
// flagged with mu_M. Builds m.stencil for step 2.
void spread_membrane_forces(Membranes& m, fluid::Fluid& fluid);
// Step 2: U_j(t) = sum of u(t) with the same weights.
void interpolate_velocity(Membranes& m, const fluid::Fields& f);
// The nodes of `box` (a slab: those it owns) at the corners of the lattice cells that hold a
// vertex, sorted, into `out` (its storage reused step after step): those that take the
// membrane's viscosity.
void flagged_nodes(const Membranes& m, const fluid::Box& box, std::vector<std::size_t>& out);
// Step 2, time-centred: U_j = sum of (u(t) + alpha (V + F + body force)) with the same weights,
// where V + F (d.vx..) is what the collision adds to the momentum at t (Eq. 11): alpha = 1/2 is the
// velocity half-way through the step, the average of the momentum before and after the collision
// (the u + F/2 of forced lattice Boltzmann schemes). alpha = 0 is U_j(t) of Eq. 25. With
// alpha = 0 the vertices are carried by a velocity that is not divergence-free next to the
// membrane (the scheme's continuity holds for u + V + F), and a cell's volume grows without
// bound (docs/validation.md, "Cells").
void interpolate_velocity(Membranes& m, const fluid::Fields& f, const fluid::Derived& d,
                          const std::array<double, 3>& body_force, double alpha);
// Beyond the paper, between steps 2 and 4 when m.conserve_volume: each cell's U_j less
// lambda dV/dX_j (a uniform normal velocity, the smallest change in the least-squares sense),
// lambda by Newton steps on V(X + U - lambda dV/dX) = V_0, so that the move returns the cell to
// its reference volume to 1e-12. The interpolated velocity is not divergence-free at the
// membrane, and a coarse cell gains or loses a few per cent of its volume over a long run
// without it (docs/validation.md, "Cells"). The gradients sum to zero: the centroid's velocity
// is unchanged. Returns the largest |lambda dV/dX_j| over all vertices (the size of the
// correction, in lattice units per step).
double conserve_volume(Membranes& m);
// Step 4 (Eq. 25): X(t+1) = X(t) + U_j(t).
void move_vertices(Membranes& m);

// phi from the meshes: phi_min + (phi_max - phi_min) times the fraction of each node's unit
// cube inside a cell (exact along x from the crossings of lines parallel to x with the
// triangles, averaged over 2 x 2 lines in y and z), summed over cells and clipped to 1.
void initialise_phase(const Membranes& m, fluid::Fluid& fluid);

// What model.md §6 reports of a cell.
struct CellState {
  Vec3 centroid, velocity;  // velocity: the mean vertex velocity of the last move
  Vec3 extent;              // Dx, Dy, Dz
  double gamma;             // 2 Dx / (Dy + Dz)
  double area, volume;      // relative to the reference state
};
CellState measure(const Cell& cell);

}  // namespace coupling
