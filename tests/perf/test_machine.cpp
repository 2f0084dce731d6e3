// perf::median, the statistic rbcflow bench reports per phase, and the load probe.
#include <gtest/gtest.h>

#include <omp.h>

#include <chrono>
#include <thread>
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

// rbcflow check's step time: two steps of five slowed thirty times (another process on the
// cores) leave the median at the fast steps' time, where the mean of them would be 13 times it.
TEST(MedianSeconds, IsTheFastStepsTimeWhenAFewAreSlowed) {
  int calls = 0;
  const auto step = [&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(calls == 1 || calls == 3 ? 60 : 2));
    ++calls;
  };
  const double s = perf::median_seconds(step, 5, 50, 0.0);
  EXPECT_EQ(calls, 5);
  EXPECT_GE(s, 2e-3);
  EXPECT_LT(s, 20e-3);
}

TEST(MedianSeconds, TimesMoreCallsUntilTheBudgetIsSpent) {
  int calls = 0;
  const auto step = [&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ++calls;
  };
  const auto t0 = std::chrono::steady_clock::now();
  perf::median_seconds(step, 3, 1000, 0.05);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(wall, 0.05);  // it went on past its 3 calls until the budget was spent
  EXPECT_LE(calls, 10);   // and stopped then: calls of at least 5 ms
  calls = 0;
  perf::median_seconds(step, 3, 4, 10.0);  // max_calls first
  EXPECT_EQ(calls, 4);
}

// The load probe's loads are really issued: more than 4 a cycle at 4 GHz on each thread would
// mean that some were dropped. (Not a speed test: a loaded machine is slower.)
TEST(LoadRate, IsPlausiblePerThread) {
  const double per_ns = perf::measure_load_rate(0.02) / 1e9;
  EXPECT_GT(per_ns, 0.0);  // a sanitizer build runs it at 0.05 a ns
  EXPECT_LT(per_ns, 16.0 * omp_get_max_threads());
}

// The stream probe reads every input and writes every output over the whole length, for
// lengths shorter than a thread's range, not a multiple of a cache line of values, or none, on
// 1 to 5 threads: out_j = (j + 1) (sum of the inputs), in both precisions; with no inputs the
// outputs are zeros.
template <class T>
void check_streams(std::size_t n) {
  std::vector<std::vector<T>> in(3, std::vector<T>(n)), out(2, std::vector<T>(n, T(-1)));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = 0; k < in.size(); ++k)
      in[k][i] = T(int(i % 13) + int(k));
  std::vector<const T*> src;
  std::vector<T*> dst;
  for (const auto& v : in)
    src.push_back(v.data());
  for (auto& v : out)
    dst.push_back(v.data());
  perf::stream_fields(src, dst, n);
  for (std::size_t i = 0; i < n; ++i) {
    const T sum = T(3 * int(i % 13) + 3);
    ASSERT_EQ(out[0][i], sum) << "n " << n << ", element " << i;
    ASSERT_EQ(out[1][i], 2 * sum) << "n " << n << ", element " << i;
  }
  perf::stream_fields({}, dst, n);
  for (std::size_t i = 0; i < n; ++i) {
    ASSERT_EQ(out[0][i], T(0)) << "n " << n << ", element " << i;
    ASSERT_EQ(out[1][i], T(0)) << "n " << n << ", element " << i;
  }
}

TEST(StreamFields, WritesTheSumOfTheInputsTimesJPlusOneEverywhere) {
  const int threads = omp_get_max_threads();
  for (int t = 1; t <= 5; ++t) {
    omp_set_num_threads(t);
    for (const std::size_t n : {0, 1, 63, 64, 65, 200, 3 * 512 + 77}) {
      check_streams<double>(n);
      check_streams<float>(n);
    }
  }
  omp_set_num_threads(threads);
}
