#include <gtest/gtest.h>

#include <stdexcept>

#include "fluid/phase_field.hpp"
#include "fluid/two_phase.hpp"

using namespace fluid;

TEST(PhaseField, MaxwellConstructionForInamuroParameters) {
  const PhaseFieldParams pf;  // a = 1, b = 6.7, T = 3.5e-2
  const Coexistence c = maxwell_construction(pf);
  EXPECT_NEAR(c.phi_min, 0.011337, 1e-5);
  EXPECT_NEAR(c.phi_max, 0.097137, 1e-5);
  // The defining conditions: equal pressure and equal chemical potential.
  EXPECT_NEAR(p0(pf, c.phi_min), p0(pf, c.phi_max), 1e-14);
  EXPECT_NEAR(chemical_potential(pf, c.phi_min), chemical_potential(pf, c.phi_max), 1e-12);
}

TEST(PhaseField, CoexistenceOnlyBelowTheCriticalTemperature) {
  PhaseFieldParams pf;
  EXPECT_TRUE(has_coexistence(pf));
  pf.temperature = 8.0 / (27.0 * 6.7) * 1.01;
  EXPECT_FALSE(has_coexistence(pf));
  EXPECT_THROW(maxwell_construction(pf), std::domain_error);
  // Approaching the critical point the two phases merge.
  pf.temperature = 8.0 / (27.0 * 6.7) * 0.99;
  const Coexistence c = maxwell_construction(pf);
  EXPECT_LT(c.phi_max - c.phi_min, 0.05);
  EXPECT_GT(c.phi_max, c.phi_min);
}

TEST(PhaseField, ViscosityInterpolatesAndClips) {
  FluidParams p;
  p.mu_outer = 0.04;
  p.mu_inner = 0.01;
  const Coexistence c = p.coexistence;
  EXPECT_DOUBLE_EQ(viscosity(p, c.phi_min), 0.04);
  EXPECT_DOUBLE_EQ(viscosity(p, c.phi_max), 0.01);
  EXPECT_DOUBLE_EQ(viscosity(p, 0.5 * (c.phi_min + c.phi_max)), 0.025);
  EXPECT_DOUBLE_EQ(viscosity(p, 0.0), 0.04);
  EXPECT_DOUBLE_EQ(viscosity(p, 1.0), 0.01);
}
