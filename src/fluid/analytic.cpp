#include "fluid/analytic.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace fluid {

double plane_poiseuille(double G, double mu, int H, double y) {
  return G / (2.0 * mu) * (y + 0.5) * (H - 0.5 - y);
}

double two_layer_poiseuille(double G, double mu_lower, double mu_upper, int H, double y_interface,
                            double y) {
  // Shear stress mu u' = G (c - s) with s = y + 1/2 the distance from the lower wall; u = 0 on
  // both walls fixes c = int(s/mu) / int(1/mu) over the gap.
  const double h = y_interface + 0.5, L = H, s = y + 0.5;
  const double c = (h * h / (2 * mu_lower) + (L * L - h * h) / (2 * mu_upper)) /
                   (h / mu_lower + (L - h) / mu_upper);
  if (s <= h) return G / mu_lower * (c * s - s * s / 2);
  const double uh = G / mu_lower * (c * h - h * h / 2);
  return uh + G / mu_upper * (c * (s - h) - (s * s - h * h) / 2);
}

double duct_centreline(double G, double mu, double a, double b) {
  // Half-widths ha (y) and hb (z); u(0,0) = 16 ha^2 G/(mu pi^3) sum_{odd i} (-1)^((i-1)/2)
  //   [1 - 1/cosh(i pi hb / (2 ha))] / i^3.
  const double ha = a / 2, hb = b / 2, pi = std::numbers::pi;
  double sum = 0;
  for (int i = 1; i < 100001; i += 2) {
    const double arg = i * pi * hb / (2 * ha);
    const double term = (((i - 1) / 2) % 2 == 0 ? 1.0 : -1.0) *
                        (1.0 - (arg > 700 ? 0.0 : 1.0 / std::cosh(arg))) / (double(i) * i * i);
    sum += term;
    if (std::abs(term) < 1e-16 * std::abs(sum)) break;
  }
  return 16 * ha * ha * G / (mu * pi * pi * pi) * sum;
}

double channel_centreline(const Box& box, double G, double mu) {
  const bool wy = box.y.face == Face::wall, wz = box.z.face == Face::wall;
  if (wy && wz) return duct_centreline(G, mu, box.ny, box.nz);
  if (wy) return G * box.ny * box.ny / (8 * mu);
  if (wz) return G * box.nz * box.nz / (8 * mu);
  return std::numeric_limits<double>::quiet_NaN();
}

double channel_width(const Box& box) {
  const bool wy = box.y.face == Face::wall, wz = box.z.face == Face::wall;
  if (wy && wz) return std::min(box.ny, box.nz);
  if (wy) return box.ny;
  if (wz) return box.nz;
  return std::min(box.ny, box.nz);
}

double pipe_centreline(const geometry::Pipe& pipe, double G, double mu) {
  const double d = geometry::size_at(pipe, 0.0);
  if (pipe.shape == geometry::PipeShape::circular) return G * d * d / (16 * mu);
  return duct_centreline(G, mu, d, d);
}

double duct_flow_rate(double G, double mu, double a, double b) {
  // Half-widths ha <= hb; Q = 4 ha^3 hb G/(3 mu) [1 - 192 ha/(pi^5 hb) sum_{odd i}
  //   tanh(i pi hb / (2 ha)) / i^5] (the series of duct_centreline, integrated over the section).
  const double ha = std::min(a, b) / 2, hb = std::max(a, b) / 2, pi = std::numbers::pi;
  double sum = 0;
  for (int i = 1; i < 10001; i += 2) {
    const double term = std::tanh(i * pi * hb / (2 * ha)) / std::pow(double(i), 5);
    sum += term;
    if (term < 1e-17 * sum) break;
  }
  return 4 * ha * ha * ha * hb * G / (3 * mu) *
         (1 - 192 * ha / (pi * pi * pi * pi * pi * hb) * sum);
}

namespace {

// Poiseuille's flow rate through a section of size d (the diameter, or a square's side):
// pi G d^4 / (128 mu), or q G d^4 / mu with q = Q mu / (G d^4) of the square duct.
double section_flow_rate(geometry::PipeShape shape, double d, double G, double mu) {
  const double d4 = d * d * d * d;
  if (shape == geometry::PipeShape::circular) return std::numbers::pi * G * d4 / (128 * mu);
  static const double q = duct_flow_rate(1.0, 1.0, 1.0, 1.0);
  return q * G * d4 / mu;
}

// Poiseuille's resistance per unit length, dp/dx over Q.
double section_resistance(geometry::PipeShape shape, double d, double mu) {
  return 1 / section_flow_rate(shape, d, 1.0, mu);
}

// Lubrication theory: the sections' resistances summed along the period (midpoint rule, 10
// samples per lattice unit).
double lubrication_resistance(const geometry::Pipe& pipe, double mu, double offset) {
  const int samples = int(std::ceil(10 * pipe.period));
  const double h = pipe.period / samples;
  double resistance = 0;
  for (int i = 0; i < samples; ++i)
    resistance +=
        section_resistance(pipe.shape, geometry::size_at(pipe, (i + 0.5) * h) - offset, mu) * h;
  return resistance;
}

}  // namespace

double pipe_flow_rate(const geometry::Pipe& pipe, double G, double mu) {
  return section_flow_rate(pipe.shape, geometry::size_at(pipe, 0.0), G, mu);
}

double lubrication_flow_rate(const geometry::Pipe& pipe, double dp, double mu, double offset) {
  return dp / lubrication_resistance(pipe, mu, offset);
}

double sampson_resistance(const geometry::Pipe& pipe, double mu) {
  if (!pipe.constriction || pipe.constriction->min_size >= pipe.size) return 0;
  const double d = pipe.constriction->min_size;
  const double a =
      pipe.shape == geometry::PipeShape::circular ? d / 2 : d / std::sqrt(std::numbers::pi);
  return 3 * mu / (a * a * a);
}

double constriction_flow_rate(const geometry::Pipe& pipe, double dp, double mu) {
  return dp / (lubrication_resistance(pipe, mu, 0.0) + sampson_resistance(pipe, mu));
}

ParabolaFit fit_parabola(const std::vector<double>& s, const std::vector<double>& u, double centre,
                         double half_width) {
  // Normal equations of u = a + k q, q = (s - centre)^2.
  double n = 0, sq = 0, sqq = 0, su = 0, squ = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double d = s[i] - centre;
    if (std::abs(d) > half_width) continue;
    const double q = d * d;
    n += 1;
    sq += q;
    sqq += q * q;
    su += u[i];
    squ += q * u[i];
  }
  ParabolaFit fit;
  const double det = n * sqq - sq * sq;
  if (n < 3 || det == 0) return fit;
  fit.curvature = (n * squ - sq * su) / det;
  fit.u0 = (su - fit.curvature * sq) / n;
  fit.radius = fit.curvature < 0 && fit.u0 > 0 ? std::sqrt(-fit.u0 / fit.curvature) : 0.0;
  return fit;
}

namespace {

// Linear interpolation weights of c between the nodes floor(c) and floor(c) + 1, clamped.
void between(double c, int n, int& j0, int& j1, double& t) {
  j0 = std::clamp(int(std::floor(c)), 0, n - 1);
  j1 = std::min(j0 + 1, n - 1);
  t = std::clamp(c - j0, 0.0, 1.0);
}

}  // namespace

std::vector<double> line_through(const Box& box, std::span<const real> field, int x, double cy,
                                 double cz, char axis) {
  const bool along_y = axis == 'y';
  int j0, j1;
  double t;
  between(along_y ? cz : cy, along_y ? box.nz : box.ny, j0, j1, t);
  std::vector<double> out;
  const int n = along_y ? box.ny : box.nz;
  for (int j = 0; j < n; ++j) {
    const std::size_t a = along_y ? box.index(x, j, j0) : box.index(x, j0, j);
    const std::size_t b = along_y ? box.index(x, j, j1) : box.index(x, j1, j);
    out.push_back((1 - t) * field[a] + t * field[b]);
  }
  return out;
}

double axis_velocity(const Box& box, const Fields& f, int x, double cy, double cz) {
  int y0, y1, z0, z1;
  double ty, tz;
  between(cy, box.ny, y0, y1, ty);
  between(cz, box.nz, z0, z1, tz);
  return (1 - ty) * (1 - tz) * f.ux[box.index(x, y0, z0)] +
         ty * (1 - tz) * f.ux[box.index(x, y1, z0)] + (1 - ty) * tz * f.ux[box.index(x, y0, z1)] +
         ty * tz * f.ux[box.index(x, y1, z1)];
}

double l2_error(const std::vector<double>& numeric, const std::vector<double>& exact) {
  if (numeric.size() != exact.size()) throw std::invalid_argument("l2_error: size mismatch");
  double num = 0, den = 0;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    num += (numeric[i] - exact[i]) * (numeric[i] - exact[i]);
    den += exact[i] * exact[i];
  }
  return std::sqrt(num / den);
}

}  // namespace fluid
