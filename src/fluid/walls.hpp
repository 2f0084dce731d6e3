#pragma once
// The stationary pipe wall as an immersed boundary: multi-direct forcing (model.md §4,
// Eqs. 17-24) on the velocity after each fluid step, and the nodes beyond the wall that carry
// no flow (model.md §3).
#include <vector>

#include "fluid/grid.hpp"
#include "geometry/pipe.hpp"
#include "ibm/kernels.hpp"

namespace fluid {

// Nodes farther than `margin` outside the wall carry no flow: if they did, the pressure drop
// would drive them too and the kernel would average that flow into the wall condition.
inline constexpr double dead_margin = 2.5;
std::vector<unsigned char> dead_nodes(const Box& box, const geometry::Pipe& pipe,
                                      double margin = dead_margin);

struct WallForcing {
  ibm::Stencil stencil;  // Peskin weights of every wall point, computed once (the wall is fixed)
  int iterations = 6;    // the paper's L
  // Work arrays: velocity before the forcing at the reached nodes, the force at the points and
  // its spread onto the nodes, the interpolated velocity at the points.
  std::vector<double> u_star[3], g_points[3], g_nodes[3], u_points[3];
};

// Throws std::invalid_argument if a point's kernel leaves the box on a non-periodic side.
WallForcing make_wall_forcing(const Box& box, const geometry::WallPoints& points, int iterations);

// u = u* + G with G from the multi-direct forcing iterations of Eqs. 20-24 (p is not corrected).
void apply_wall_forcing(WallForcing& w, Fields& f);

// Largest |u| interpolated at a wall point (Eq. 17).
double wall_slip(WallForcing& w, const Fields& f);

}  // namespace fluid
