#pragma once
// Exact solutions used by `rbcflow check`, the outputs and the tests.
#include <vector>

#include "fluid/grid.hpp"

namespace fluid {

// Plane Poiseuille between half-way walls at y = -1/2 and y = H - 1/2 (node y = 0 .. H-1),
// driven by the pressure gradient G (or a body force G): u(y) = G/(2 mu) (y + 1/2)(H - 1/2 - y).
double plane_poiseuille(double G, double mu, int H, double y);

// Two-layer plane Poiseuille between the same walls: viscosity mu_lower for y < y_interface,
// mu_upper above; continuous velocity and shear stress across the interface.
double two_layer_poiseuille(double G, double mu_lower, double mu_upper, int H, double y_interface,
                            double y);

// Centreline velocity of a rectangular duct of widths a (y) and b (z) (series solution,
// White, Viscous Fluid Flow, Eq. 3-48), terms until the next is below 1e-16 of the sum.
double duct_centreline(double G, double mu, double a, double b);

// Centreline velocity of the box as a channel: walls on y only (plane Poiseuille, width ny), on z
// only, or both (duct). Returns NaN when neither axis has walls (no steady flow).
double channel_centreline(const Box& box, double G, double mu);
// The width that makes t* dimensionless without a cell: the smaller wall-bounded width.
double channel_width(const Box& box);

// Relative L2 error ||numeric - exact|| / ||exact||.
double l2_error(const std::vector<double>& numeric, const std::vector<double>& exact);

}  // namespace fluid
