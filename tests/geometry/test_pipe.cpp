// Pipe shapes (Eq. 26), wall distance and wall points.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "geometry/pipe.hpp"

using namespace geometry;

namespace {
Pipe constricted(PipeShape shape) {
  Pipe p;
  p.shape = shape;
  p.size = 49.6;
  p.cy = p.cz = 27.5;
  p.period = 105;
  p.constriction = Constriction{40, 10, 19.2};
  return p;
}
}  // namespace

TEST(Pipe, CosineConstrictionOfEq26) {
  const Pipe p = constricted(PipeShape::circular);
  EXPECT_DOUBLE_EQ(size_at(p, 10.0), 49.6);
  EXPECT_DOUBLE_EQ(size_at(p, 40.0), 49.6);
  EXPECT_NEAR(size_at(p, 50.0), 19.2, 1e-12);  // Lp + Ls: the narrowest
  EXPECT_NEAR(size_at(p, 45.0), 0.5 * (49.6 + 19.2), 1e-12);
  EXPECT_DOUBLE_EQ(size_at(p, 60.0), 49.6);
  EXPECT_NEAR(size_at(p, 40.0 + 1e-6), 49.6, 1e-9);       // smooth at the ends
  EXPECT_DOUBLE_EQ(size_at(p, 145.0), size_at(p, 40.0));  // periodic along x
  EXPECT_NEAR(contour_at(p, 50.0), std::numbers::pi * 19.2, 1e-12);
}

TEST(Pipe, WallDistance) {
  Pipe straight = constricted(PipeShape::circular);
  straight.constriction.reset();
  EXPECT_NEAR(wall_distance(straight, 3, 27.5, 27.5), -24.8, 1e-12);
  EXPECT_NEAR(wall_distance(straight, 3, 27.5 + 30, 27.5), 5.2, 1e-12);
  Pipe square = straight;
  square.shape = PipeShape::square;
  EXPECT_NEAR(wall_distance(square, 3, 27.5 + 26.8, 27.5 + 26.8), std::sqrt(2.0) * 2, 1e-12);
  EXPECT_NEAR(wall_distance(square, 3, 27.5 + 20, 27.5), -4.8, 1e-12);
  // Near the steep constriction the nearest wall lies upstream: closer than the radial gap.
  const Pipe c = constricted(PipeShape::circular);
  const double radial = std::hypot(0.0, 14.0) - 0.5 * size_at(c, 50.0);  // 4.4 at x = 50
  const double d = wall_distance(c, 50, 27.5 + 14.0, 27.5);
  EXPECT_GT(d, 0.0);
  EXPECT_LT(d, radial);
}

// The dead-node test's early exits give the answer of the full search, node by node, in both
// shapes, around the constriction and along the straight part, for thresholds on both sides of 0.
TEST(Pipe, FartherThanAgreesWithTheDistance) {
  const double ds[] = {2.5, 1.0, 0.0, -0.5};
  for (PipeShape shape : {PipeShape::circular, PipeShape::square}) {
    const Pipe p = constricted(shape);
    int differ[4] = {}, near[4] = {}, far[4] = {};
    for (int x = 30; x <= 70; x += 2)
      for (int y = 0; y < 56; ++y)
        for (int z = 0; z < 56; z += 3) {
          const double w = wall_distance(p, x, y, z);
          for (int k = 0; k < 4; ++k) {
            differ[k] += farther_than(p, x, y, z, ds[k]) != (w > ds[k]);
            near[k] += std::abs(w - ds[k]) < 0.5;
            far[k] += w > ds[k];
          }
        }
    for (int k = 0; k < 4; ++k) {
      SCOPED_TRACE((shape == PipeShape::circular ? "circular, d " : "square, d ") +
                   std::to_string(ds[k]));
      EXPECT_EQ(differ[k], 0);
      EXPECT_GT(near[k], 100);  // the threshold is crossed many times
      EXPECT_GT(far[k], 1000);
    }
  }
}

TEST(Pipe, WallPointsOnRings) {
  Pipe straight = constricted(PipeShape::circular);
  straight.constriction.reset();
  const WallPoints w = make_wall_points(straight, 100, 0.0);
  EXPECT_EQ(w.rings, 105);
  EXPECT_EQ(w.x.size(), 10500u);  // the paper's N = 100 per ring
  EXPECT_NEAR(w.contour_spacing, std::numbers::pi * 49.6 / 100, 1e-12);
  EXPECT_DOUBLE_EQ(w.ring_spacing, 1.0);
  for (std::size_t k = 0; k < w.x.size(); ++k)
    ASSERT_NEAR(std::hypot(w.y[k] - 27.5, w.z[k] - 27.5), 24.8, 1e-12);
  // By spacing: at most 1.0 along the contour; a square ring has its corners.
  const WallPoints s = make_wall_points(constricted(PipeShape::square), 0, 1.0);
  EXPECT_LE(s.contour_spacing, 1.0);
  EXPECT_LE(s.ring_spacing, 1.0 + 1e-12);
  EXPECT_GT(s.rings, 105);  // extra rings where the constriction is steep
  EXPECT_DOUBLE_EQ(s.y[0], 27.5 - 24.8);
  EXPECT_DOUBLE_EQ(s.z[0], 27.5 - 24.8);
}
