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
