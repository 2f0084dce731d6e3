#pragma once
// Pipes along x: circular or square, straight or with the cosine constriction of Eq. 26; the
// signed distance from the wall and the wall points of the immersed boundary (model.md §4).
#include <optional>
#include <vector>

namespace geometry {

enum class PipeShape { circular, square };

struct Constriction {
  double start = 0;        // Lp
  double half_length = 0;  // Ls (the constriction is 2 Ls long)
  double min_size = 0;     // Dmin, or Ld of a square pipe
};

struct Pipe {
  PipeShape shape = PipeShape::circular;
  double size = 0;            // diameter Dmax, or side Ly of a square pipe
  double cy = 0, cz = 0;      // the axis
  double period = 0;          // the box length nx: the pipe repeats along x
  std::optional<Constriction> constriction;
};

// Diameter (or side) at x, Eq. 26; x is taken modulo the period.
double size_at(const Pipe& pipe, double x);
// Length of the cross-section's contour at x (pi D, or 4 L).
double contour_at(const Pipe& pipe, double x);
// Signed distance from the wall, negative inside; exact for a straight pipe, and the distance
// to the nearest wall point of the (x, contour) surface sampled every 0.01 near a constriction.
double wall_distance(const Pipe& pipe, double x, double y, double z);
// wall_distance(pipe, x, y, z) > d, the same answer from the same samples, with early exits
// (the test for dead nodes: most nodes are decided without the search along x).
bool farther_than(const Pipe& pipe, double x, double y, double z, double d);

struct WallPoints {
  std::vector<double> x, y, z;
  int rings = 0;
  double contour_spacing = 0;  // largest spacing between neighbours along a ring
  double ring_spacing = 0;     // largest distance between neighbouring rings along the wall
};

// Rings of points sampling the wall: one ring at every integer x, and more between them where
// the wall is steep, so that neighbouring rings are at most `ring_gap` apart along the wall.
// Each ring has points_per_ring points (> 0), or the smallest multiple of 4 that gives a spacing of
// at most `spacing` along the contour (points_per_ring = 0). A square pipe's rings start at a
// corner.
WallPoints make_wall_points(const Pipe& pipe, int points_per_ring, double spacing,
                            double ring_gap = 1.0);

}  // namespace geometry
