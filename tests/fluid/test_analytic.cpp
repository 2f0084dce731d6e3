#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "fluid/analytic.hpp"
#include "geometry/pipe.hpp"

using namespace fluid;

TEST(Analytic, SquareDuctCentrelineMatchesTheSeriesConstant) {
  // model.md §6: U_max = 0.07367 G L^2 / mu for a square duct of side L.
  EXPECT_NEAR(duct_centreline(1.0, 1.0, 1.0, 1.0), 0.07367, 5e-6);
  // A very wide duct tends to plane Poiseuille G a^2 / (8 mu).
  EXPECT_NEAR(duct_centreline(2.0, 0.5, 1.0, 50.0), 2.0 / (8 * 0.5), 1e-12);
}

TEST(Analytic, TwoLayerProfileIsContinuousWithContinuousStress) {
  const double G = 1e-5, m1 = 0.0094, m2 = 0.0393, yi = 15.5;
  const int H = 32;
  const double e = 1e-6;
  EXPECT_NEAR(two_layer_poiseuille(G, m1, m2, H, yi, yi - e),
              two_layer_poiseuille(G, m1, m2, H, yi, yi + e), 1e-7);
  const double d1 = (two_layer_poiseuille(G, m1, m2, H, yi, yi - e) -
                     two_layer_poiseuille(G, m1, m2, H, yi, yi - 2 * e)) /
                    e;
  const double d2 = (two_layer_poiseuille(G, m1, m2, H, yi, yi + 2 * e) -
                     two_layer_poiseuille(G, m1, m2, H, yi, yi + e)) /
                    e;
  EXPECT_NEAR(m1 * d1, m2 * d2, 1e-6 * std::abs(m1 * d1));
  EXPECT_NEAR(two_layer_poiseuille(G, m1, m2, H, yi, -0.5), 0.0, 1e-15);
  EXPECT_NEAR(two_layer_poiseuille(G, m1, m2, H, yi, H - 0.5), 0.0, 1e-15);
  // Equal viscosities give plane Poiseuille.
  EXPECT_NEAR(two_layer_poiseuille(G, m2, m2, H, yi, 7.0), plane_poiseuille(G, m2, H, 7.0), 1e-15);
}

TEST(Analytic, L2Error) {
  EXPECT_DOUBLE_EQ(l2_error({1.0, 2.0}, {1.0, 2.0}), 0.0);
  EXPECT_NEAR(l2_error({1.1, 0.0}, {1.0, 0.0}), 0.1, 1e-12);
}

TEST(Analytic, DuctFlowRateMatchesTheSeriesConstants) {
  // A square of side L: Q = 0.0351443 G L^4 / mu (Shah & London 1978: 0.5623 with the half-side).
  EXPECT_NEAR(duct_flow_rate(1.0, 1.0, 1.0, 1.0), 0.0351443, 1e-7);
  EXPECT_NEAR(duct_flow_rate(3.0, 0.5, 2.0, 2.0), 0.5623081 * 3.0 / 0.5, 1e-6);
  // A wide duct: plane Poiseuille G h^3 w / (12 mu) less the side walls' share, 192 / pi^5 x
  // (31/32) zeta(5) h / w = 0.630248 h / w.
  const double side_walls = 192 / std::pow(std::numbers::pi, 5) * 31 / 32 * 1.0369277551433699;
  EXPECT_NEAR(duct_flow_rate(1.0, 1.0, 100.0, 1.0) / (100.0 / 12), 1 - side_walls / 100, 1e-12);
}

namespace {

geometry::Pipe pipe_of(geometry::PipeShape shape, double size, double period, double min_size) {
  geometry::Pipe p;
  p.shape = shape;
  p.size = size;
  p.period = period;
  if (min_size > 0) p.constriction = geometry::Constriction{20.0, 5.0, min_size};
  return p;
}

}  // namespace

TEST(Analytic, StraightPipesGivePoiseuillesFlowRate) {
  const double dp = 1e-3, mu = 0.2, L = 52;
  const geometry::Pipe circle = pipe_of(geometry::PipeShape::circular, 24.8, L, 0);
  const double hagen = std::numbers::pi * std::pow(24.8, 4) * dp / (128 * mu * L);
  EXPECT_NEAR(lubrication_flow_rate(circle, dp, mu) / hagen, 1.0, 1e-12);
  EXPECT_NEAR(lubrication_flow_rate(circle, dp, mu, 1.0) / hagen, std::pow(23.8 / 24.8, 4), 1e-12);
  const geometry::Pipe square = pipe_of(geometry::PipeShape::square, 24.8, L, 0);
  EXPECT_NEAR(lubrication_flow_rate(square, dp, mu) / duct_flow_rate(dp / L, mu, 24.8, 24.8), 1.0,
              1e-12);
  // pipe_flow_rate is the same Q at G = dp / L, and its ratio to pipe_centreline is the
  // centreline over the mean: 2 for a circle, 2.0963 for a square (Shah & London 1978).
  EXPECT_NEAR(pipe_flow_rate(circle, dp / L, mu) / hagen, 1.0, 1e-12);
  const double area = std::numbers::pi * 24.8 * 24.8 / 4;
  EXPECT_NEAR(pipe_centreline(circle, 1, 1) * area / pipe_flow_rate(circle, 1, 1), 2.0, 1e-12);
  EXPECT_NEAR(pipe_flow_rate(square, dp / L, mu) / duct_flow_rate(dp / L, mu, 24.8, 24.8), 1.0,
              1e-12);
  EXPECT_NEAR(pipe_centreline(square, 1, 1) * 24.8 * 24.8 / pipe_flow_rate(square, 1, 1), 2.0963,
              1e-4);
  // Nothing narrows: no entrance loss.
  EXPECT_EQ(sampson_resistance(circle, mu), 0.0);
  EXPECT_DOUBLE_EQ(constriction_flow_rate(circle, dp, mu), lubrication_flow_rate(circle, dp, mu));
}

TEST(Analytic, AConstrictionAddsSampsonsResistanceOfItsThroat) {
  const double dp = 1e-3, mu = 0.2;
  const geometry::Pipe circle = pipe_of(geometry::PipeShape::circular, 24.8, 52, 9.6);
  EXPECT_NEAR(sampson_resistance(circle, mu), 3 * mu / std::pow(4.8, 3), 1e-15);
  EXPECT_NEAR(dp / constriction_flow_rate(circle, dp, mu),
              dp / lubrication_flow_rate(circle, dp, mu) + 3 * mu / std::pow(4.8, 3), 1e-12);
  // A square throat of side Ld counts as the circle of its area.
  const geometry::Pipe square = pipe_of(geometry::PipeShape::square, 24.8, 52, 9.6);
  EXPECT_NEAR(sampson_resistance(square, mu),
              3 * mu / std::pow(9.6 / std::sqrt(std::numbers::pi), 3), 1e-15);
  // The steep throat takes most of the drop: lubrication alone gives 2.56 times the flow here.
  EXPECT_GT(lubrication_flow_rate(circle, dp, mu) / constriction_flow_rate(circle, dp, mu), 2.0);
}
