#include <gtest/gtest.h>

#include "fluid/analytic.hpp"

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
