#pragma once
// Exact solutions used by `rbcflow check`, the outputs and the tests.
#include <span>
#include <vector>

#include "fluid/grid.hpp"
#include "geometry/pipe.hpp"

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

// Centreline velocity of Poiseuille flow through the pipe's inlet section (x = 0, model.md §6):
// G R^2 / (4 mu) for a circle, the duct series (0.07367 G L^2 / mu) for a square.
double pipe_centreline(const geometry::Pipe& pipe, double G, double mu);

// Lubrication theory of a slowly varying circular pipe: Q = dp / int_0^period 128 mu /
// (pi (D(x) - offset)^4) dx (midpoint rule, 10 samples per lattice unit), with D - offset the
// hydraulic diameter (offset: twice the wall's hydraulic-radius shortfall; 0 for the nominal D).
double lubrication_flow_rate(const geometry::Pipe& pipe, double dp, double mu, double offset = 0.0);

// Least-squares fit u = u0 + k (s - centre)^2 to the samples with |s - centre| <= half_width;
// radius is where the parabola reaches zero, sqrt(-u0 / k).
struct ParabolaFit {
  double u0 = 0, curvature = 0, radius = 0;
};
ParabolaFit fit_parabola(const std::vector<double>& s, const std::vector<double>& u, double centre,
                         double half_width);

// A field along y (axis 'y') or z through the point (x, cy, cz), linearly interpolated across
// the other axis (the pipe axis may lie between nodes); one value per node of the line.
std::vector<double> line_through(const Box& box, std::span<const real> field, int x, double cy,
                                 double cz, char axis);
// u_x at (x, cy, cz), bilinear in y and z.
double axis_velocity(const Box& box, const Fields& f, int x, double cy, double cz);

// Relative L2 error ||numeric - exact|| / ||exact||.
double l2_error(const std::vector<double>& numeric, const std::vector<double>& exact);

}  // namespace fluid
