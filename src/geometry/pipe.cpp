#include "geometry/pipe.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace geometry {

namespace {

constexpr double pi = std::numbers::pi;

double wrap(double x, double period) {
  if (period <= 0) return x;
  x = std::fmod(x, period);
  return x < 0 ? x + period : x;
}

// Reach along x of the search for the nearest wall point next to a constriction.
constexpr double search_reach = 4.0;

// Signed distance from the contour of a cross-section of the given size (negative inside).
double contour_distance(const Pipe& pipe, double size, double y, double z) {
  const double half = 0.5 * size;
  const double dy = y - pipe.cy, dz = z - pipe.cz;
  if (pipe.shape == PipeShape::circular) return std::hypot(dy, dz) - half;
  const double qy = std::abs(dy) - half, qz = std::abs(dz) - half;
  const double outside = std::hypot(std::max(qy, 0.0), std::max(qz, 0.0));
  return outside + std::min(std::max(qy, qz), 0.0);
}

// The same within the cross-section at x.
double section_distance(const Pipe& pipe, double x, double y, double z) {
  return contour_distance(pipe, size_at(pipe, x), y, z);
}

// The samples dx of the search along x: the same in wall_distance and farther_than.
template <class Visit>
void for_samples(Visit&& visit) {
  for (double dx = -search_reach; dx <= search_reach; dx += 0.01)
    if (!visit(dx)) return;
}

// True when x lies within `reach` of the constriction (periodically).
bool near_constriction(const Pipe& pipe, double x, double reach) {
  if (!pipe.constriction) return false;
  const Constriction& c = *pipe.constriction;
  for (double shift : {-pipe.period, 0.0, pipe.period}) {
    const double xs = x + shift;
    if (xs >= c.start - reach && xs <= c.start + 2 * c.half_length + reach) return true;
  }
  return false;
}

}  // namespace

double size_at(const Pipe& pipe, double x) {
  if (!pipe.constriction) return pipe.size;
  const Constriction& c = *pipe.constriction;
  const double xw = wrap(x, pipe.period);
  if (xw < c.start || xw > c.start + 2 * c.half_length) return pipe.size;
  const double k = std::cos(pi * (xw - c.start) / c.half_length);  // Eq. 26
  return 0.5 * pipe.size * (1 + k) + 0.5 * c.min_size * (1 - k);
}

double contour_at(const Pipe& pipe, double x) {
  return (pipe.shape == PipeShape::circular ? pi : 4.0) * size_at(pipe, x);
}

double wall_distance(const Pipe& pipe, double x, double y, double z) {
  const double here = section_distance(pipe, x, y, z);
  if (here <= 0 || !near_constriction(pipe, x, search_reach)) return here;
  // Outside a constricted section the nearest wall may lie at another x.
  double best = here;
  for_samples([&](double dx) {
    const double s = std::max(section_distance(pipe, x + dx, y, z), 0.0);
    best = std::min(best, std::hypot(dx, s));
    return true;
  });
  return best;
}

bool farther_than(const Pipe& pipe, double x, double y, double z, double d) {
  const double here = section_distance(pipe, x, y, z);
  if (here <= d) return false;  // wall_distance <= here
  if (!near_constriction(pipe, x, search_reach)) return true;
  // Every sample is at least as far as the widest section: the section's distance shrinks as
  // the section grows (Eq. 26 keeps the size between Dmin and Dmax).
  const double widest = std::max(pipe.size, pipe.constriction->min_size);
  if (contour_distance(pipe, widest, y, z) > d) return true;
  bool farther = true;
  for_samples([&](double dx) {
    if (std::abs(dx) > d) return true;  // hypot(dx, s) >= |dx| > d
    const double s = std::max(section_distance(pipe, x + dx, y, z), 0.0);
    farther = std::hypot(dx, s) > d;
    return farther;
  });
  return farther;
}

WallPoints make_wall_points(const Pipe& pipe, int points_per_ring, double spacing,
                            double ring_gap) {
  WallPoints w;
  const int nx = int(std::lround(pipe.period));
  // Ring positions: integer x, subdivided where the wall's length along x exceeds ring_gap.
  std::vector<double> xs;
  for (int i = 0; i < nx; ++i) {
    double arc = 0;
    constexpr int samples = 50;
    for (int s = 0; s < samples; ++s) {
      const double a = i + double(s) / samples, b = i + double(s + 1) / samples;
      arc += std::hypot(b - a, 0.5 * (size_at(pipe, b) - size_at(pipe, a)));
    }
    const int parts = std::max(1, int(std::ceil(arc / ring_gap - 1e-9)));
    for (int k = 0; k < parts; ++k) xs.push_back(i + double(k) / parts);
    w.ring_spacing = std::max(w.ring_spacing, arc / parts);
  }
  for (double x : xs) {
    const double size = size_at(pipe, x), contour = contour_at(pipe, x);
    int n = points_per_ring;
    if (n <= 0) {  // a multiple of 4: the ring keeps the mirror symmetries of the section
      n = 4 * int(std::ceil(contour / spacing / 4.0 - 1e-9));
    }
    w.contour_spacing = std::max(w.contour_spacing, contour / n);
    for (int k = 0; k < n; ++k) {
      double y, z;
      if (pipe.shape == PipeShape::circular) {
        const double t = 2 * pi * k / n;
        y = pipe.cy + 0.5 * size * std::cos(t);
        z = pipe.cz + 0.5 * size * std::sin(t);
      } else {  // walk the perimeter from the corner (-h, -h), counter-clockwise
        const double h = 0.5 * size, s = 4 * size * k / n;
        const int side = std::min(3, int(s / size));
        const double t = s - side * size;
        const double py[4] = {-h + t, h, h - t, -h}, pz[4] = {-h, -h + t, h, h - t};
        y = pipe.cy + py[side];
        z = pipe.cz + pz[side];
      }
      w.x.push_back(x);
      w.y.push_back(y);
      w.z.push_back(z);
    }
  }
  w.rings = int(xs.size());
  return w;
}

}  // namespace geometry
