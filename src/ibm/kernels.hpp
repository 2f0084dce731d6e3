#pragma once
// Immersed-boundary kernels and the interpolation/spreading between Lagrangian points and the
// lattice (Eqs. 17-19, 21, 23). Plain arrays: no fluid types here.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "lattice/real.hpp"
#include "lattice/slab.hpp"

namespace ibm {

// Peskin's 4-point kernel (Eq. 19), support |r| < 2.
double peskin4(double r);
// The trilinear kernel 1 - |r|, support |r| < 1 (the membrane coupling of Section 3.3).
double trilinear(double r);

enum class Kernel { peskin4, trilinear };

// The lattice as the IBM sees it: sizes, which axes wrap, and which nodes may take a force.
struct Grid {
  int nx = 1, ny = 1, nz = 1;
  int px = 0;  // the fields' row pitch (fluid::Box::px); 0: nx, rows without padding
  bool periodic[3] = {true, false, false};
  const unsigned char* dead = nullptr;  // optional: nodes that carry no flow (skipped)
  // A slab of a box split along x: nx is the slab's with its ghosts, x wraps with the whole
  // box's period, and nodes that another slab owns are skipped (their weights are that slab's
  // share of the sums; Exchange::sum adds the shares).
  lattice::Slab slab;
  int pitch() const { return px > 0 ? px : nx; }
  std::size_t index(int x, int y, int z) const {
    return std::size_t(x) + std::size_t(pitch()) * (std::size_t(y) + std::size_t(ny) * z);
  }
};

// The weights W(x - X_k) of every point k on the nodes of its support, stored both ways so that
// interpolation (by point) and spreading (by node) are gathers: no write races, and the same sums
// in the same order on any number of threads.
struct Stencil {
  std::size_t points = 0;
  std::vector<std::size_t> point_begin;  // per point: range in point_node / point_weight
  std::vector<std::size_t> point_node;
  std::vector<double> point_weight;
  std::vector<std::size_t> nodes;       // the nodes reached by any point
  std::vector<std::size_t> node_begin;  // per reached node: range in node_point / node_weight
  std::vector<std::uint32_t> node_point;
  std::vector<double> node_weight;
  // The entry (in point order) of each node-ordered entry: node_weight[j] =
  // point_weight[node_entry[j]].
  std::vector<std::uint32_t> node_entry;
  // build_stencil's work arrays, reused: (node, entry) pairs to sort, and each entry's point;
  // update_stencil_weights' new weights.
  std::vector<std::uint64_t> work;
  std::vector<std::uint32_t> work_point;
  std::vector<double> work_weight;
};

// The same weights of Peskin's kernel in separable form, for interpolation: per point the 4
// nodes along each axis (x wrapped, y and z as offsets into the field) and their 1-D weights;
// 192 bytes per point where the Stencil streams 16 per weight (64 per point). Which of the 64
// nodes count (a nonzero weight on a live node) is one bit each. interpolate() with it gives the
// Stencil's sums to round-off: the same weights (w_x w_y) w_z (a run's w_x (w_y w_z)), summed in
// another fixed order, on any number of threads the same bits.
// The points that lie in runs along x (Run) are taken a run at a time, the others one by one.
// The points are held in the order of their first node in memory (z, then y, then x), not in
// the order given: consecutive points then read neighbouring lines of the field, which the
// caches and their prefetchers follow (a pipe's rings, in the order given, jump across all of
// z from one point to the next; 20-30 % slower). Point::index is the point's number as given.
struct SeparableStencil {
  struct Point {
    std::uint32_t x[4];
    std::uint64_t y[4], z[4];
    double wx[4], wy[4], wz[4];
    std::uint64_t live;   // bit kx + 4 ky + 16 kz
    bool row;             // x[q] = x[0] + q: a line of 4 nodes, taken as one short vector
    std::uint32_t index;  // the point's number in the order given (where its value goes)
  };
  // Points on a line along x, one node apart, with the same nodes in y and z and the same
  // weights (a pipe's rings in its straight stretches: one at every integer x, copies of each
  // other along the axis), each of the 16 lines (ky, kz) live or dead over the run's whole
  // length. Eq. 18 factored: U_i = sum_kx w_x[kx] L(x_0 + i + kx), with L(x) the sum of
  // w_y w_z u(x, y, z) over the live lines, so that each node of the lines is read once, not by
  // each of the 4 points it is a node of.
  struct Run {
    std::uint32_t count;       // points, at most kMaxRun; columns of L: count + 3
    std::uint32_t point;       // its first point in run_index
    std::uint32_t line_begin;  // its live lines in line_node and line_weight
    std::uint32_t line_end;
    double wx[4];
  };
  static constexpr std::uint32_t kMaxRun = 61;  // L's columns in one stack array of 64
  static constexpr std::uint32_t kMinRun = 4;   // shorter: point by point
  std::vector<Point> points;                    // the points not in a run
  std::vector<Run> runs;                        // in the order of their first node
  std::vector<std::uint64_t> line_node;         // a run's live line: its node at x_0
  std::vector<double> line_weight;              // and w_y w_z
  std::vector<std::uint32_t> run_index;         // the runs' points' numbers as given, along x
  std::size_t size() const { return points.size() + run_index.size(); }
};

// Throws std::invalid_argument when a point's support leaves a non-periodic side of the grid.
Stencil build_stencil(const Grid& grid, const std::vector<double>& x, const std::vector<double>& y,
                      const std::vector<double>& z, Kernel kernel);
// The same into s, reusing its memory: a stencil rebuilt every step (a moving cell's) allocates
// nothing once its vectors have grown to their sizes.
void build_stencil(const Grid& grid, const std::vector<double>& x, const std::vector<double>& y,
                   const std::vector<double>& z, Kernel kernel, Stencil& s);
// The weights of s, built by build_stencil for the same grid, kernel and number of points,
// computed again for the points' new places, where each point still reaches the nodes it
// reached, with a nonzero weight on each (a cell's vertices move by far less than a lattice
// spacing a step): the same arrays as build_stencil would give, without its sort. Returns false,
// s unchanged (but for its work arrays), where the nodes or the entries would differ: then
// build_stencil is needed. Throws as build_stencil does, s unchanged too.
bool update_stencil_weights(const Grid& grid, const std::vector<double>& x,
                            const std::vector<double>& y, const std::vector<double>& z,
                            Kernel kernel, Stencil& s);

// U_k = sum_x u(x) W(x - X_k) (Eq. 17) and G(x) = sum_k G_k W(x - X_k) dV (Eq. 21, dV = 1, one
// value per reached node in s.nodes order), for the three components in one pass over the weights.
struct Vector3 {
  double* c[3];
};
struct ConstVector3 {
  const double* c[3];
};
// A vector field on the lattice (the fluid's precision, lattice::real).
struct LatticeVector3 {
  const lattice::real* c[3];
};
void interpolate(const Stencil& s, LatticeVector3 field, Vector3 at_points);
// Peskin's kernel only (the wall's points); same contract as build_stencil.
SeparableStencil build_separable_stencil(const Grid& grid, const std::vector<double>& x,
                                         const std::vector<double>& y,
                                         const std::vector<double>& z);
void interpolate(const SeparableStencil& s, LatticeVector3 field, Vector3 at_points);
void spread(const Stencil& s, ConstVector3 at_points, Vector3 at_nodes);

// The spread's first half for a run r of s (the transpose of its interpolation along x): its
// points' values spread along x over its count + 3 columns, C(c) = (w_x0 G_c + w_x1 G_c-1) +
// (w_x2 G_c-2 + w_x3 G_c-3), G_i the value at its point i (0 off the run), into columns[a][c].
// The nodes its lines reach (RunReach) then take w_y w_z C of their column.
void spread_along_x(const SeparableStencil& s, const SeparableStencil::Run& r,
                    ConstVector3 at_points, double* const columns[3]);
// Every node that a run's line puts a column on: line (in s.line_node) of run r at column c,
// sorted by node, then line (so by run, then line).
struct RunReach {
  std::uint64_t node;
  std::uint32_t run, line, column;
};
std::vector<RunReach> run_reach(const SeparableStencil& s);

}  // namespace ibm
