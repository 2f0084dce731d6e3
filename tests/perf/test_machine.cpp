// perf::median, the statistic rbcflow bench reports per phase.
#include <gtest/gtest.h>

#include <vector>

#include "perf/machine.hpp"

TEST(Median, OddCountIsTheMiddleValueWhateverTheOrder) {
  EXPECT_EQ(perf::median({5.0, 1.0, 3.0}), 3.0);
  EXPECT_EQ(perf::median({2.0, 9.0, 1.0, 8.0, 7.0}), 7.0);
  EXPECT_EQ(perf::median({4.0}), 4.0);
}

TEST(Median, EvenCountIsTheMeanOfTheTwoMiddleValues) {
  EXPECT_EQ(perf::median({4.0, 1.0}), 2.5);
  EXPECT_EQ(perf::median({10.0, 1.0, 3.0, 2.0}), 2.5);
}

// A slowed step (as a shared machine gives now and then) moves the mean, not the median.
TEST(Median, IgnoresAFewSlowSteps) {
  std::vector<double> steps(19, 10.0e-3);
  steps[3] = 21.0e-3;
  steps[11] = 18.0e-3;
  EXPECT_EQ(perf::median(steps), 10.0e-3);
}

TEST(Median, OfNothingIsZero) { EXPECT_EQ(perf::median({}), 0.0); }
