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

// Flow rate of steady Poiseuille flow through a rectangular duct of sides a and b: the series of
// duct_centreline integrated over the section (a square of side L: 0.035144 G L^4 / mu).
double duct_flow_rate(double G, double mu, double a, double b);

// Flow rate of Poiseuille flow through the pipe's inlet section (x = 0), as pipe_centreline:
// pi G D^4 / (128 mu) for a circle, duct_flow_rate for a square. Its ratio to pipe_centreline
// turns a flow rate into the centreline speed of that section.
double pipe_flow_rate(const geometry::Pipe& pipe, double G, double mu);

// Lubrication theory of a slowly varying pipe: Q = dp / int_0^period r(D(x) - offset) dx with
// Poiseuille's resistance per length r = 128 mu / (pi D^4) of a circle, mu / (0.035144 D^4) of a
// square of side D (midpoint rule, 10 samples per lattice unit); D - offset the hydraulic size
// (offset: twice the wall's hydraulic-radius shortfall; 0 for the nominal D).
double lubrication_flow_rate(const geometry::Pipe& pipe, double dp, double mu, double offset = 0.0);

// Sampson's (1891) resistance of a circular hole of radius a in a plane wall, 3 mu / a^3: the
// pressure lost where the flow converges into the throat and spreads out after it, which
// lubrication theory leaves out when the pipe narrows over a length comparable with the throat
// (a = Dmin / 2; a square throat of side Ld as the circle of its area, a = Ld / sqrt(pi)). 0 for
// a pipe without a constriction.
double sampson_resistance(const geometry::Pipe& pipe, double mu);

// Steady Stokes flow through the pipe, lubrication theory's resistance (nominal D) plus
// Sampson's: Q = dp / (R_lub + 3 mu / a^3), the estimate Dagan, Weinbaum & Pfeffer (1982, J.
// Fluid Mech. 115) found close for a pore of any length. Against the simulated flow through
// the throat (docs/validation.md, "Flow through a constriction, estimated"): within 15 % from
// the gentle constriction to the paper's steep one, where lubrication theory alone gives 1.2-3
// times the flow.
double constriction_flow_rate(const geometry::Pipe& pipe, double dp, double mu);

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
