// perf::median, the statistic rbcflow bench reports per phase, and the load probe.
#include <gtest/gtest.h>

#include <omp.h>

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

// The load probe's loads are really issued: more than 4 a cycle at 4 GHz on each thread would
// mean that some were dropped. (Not a speed test: a loaded machine is slower.)
TEST(LoadRate, IsPlausiblePerThread) {
  const double per_ns = perf::measure_load_rate(0.02) / 1e9;
  EXPECT_GT(per_ns, 0.0);  // a sanitizer build runs it at 0.05 a ns
  EXPECT_LT(per_ns, 16.0 * omp_get_max_threads());
}
