#include "perf/machine.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <memory>

namespace perf {

namespace {

volatile double g_sink;  // the probes' results land here, so that no pass can be dropped or moved

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

Bandwidth measure_bandwidth(std::size_t bytes_per_array, int repeats) {
  const std::size_t n = bytes_per_array / sizeof(double);
  std::unique_ptr<double[]> a(new double[n]), b(new double[n]), c(new double[n]);
  double* const pa = a.get();
  double* const pb = b.get();
  double* const pc = c.get();
  const auto len = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < len; ++i) {  // first touch by the threads that use the pages
    pa[i] = 0.0;
    pb[i] = 1.0;
    pc[i] = 2.0;
  }
  double best_copy = 1e300, best_triad = 1e300;
  for (int r = 0; r < repeats; ++r) {
    double t = now();
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t i = 0; i < len; ++i)
      pa[i] = pb[i];
    best_copy = std::min(best_copy, now() - t);
    t = now();
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t i = 0; i < len; ++i)
      pa[i] = pb[i] + 0.5 * pc[i];
    best_triad = std::min(best_triad, now() - t);
  }
  g_sink = pa[n / 2];
  return {16.0 * double(n) / best_copy / 1e9, 24.0 * double(n) / best_triad / 1e9};
}

// The widest vector this build targets, as a GCC vector type: the compiler turns acc * m + s
// into one FMA instruction per vector.
#if defined(__AVX512F__)
constexpr int kWidth = 8;
#elif defined(__AVX2__)
constexpr int kWidth = 4;
#else
constexpr int kWidth = 1;
#endif
using Vec = double __attribute__((vector_size(kWidth * sizeof(double))));

int fma_vector_doubles() { return kWidth; }

namespace {
// 16 independent chains of FMAs: enough to cover 2 FMA units x 4 cycles of latency.
__attribute__((noinline)) void fma_chains(long iterations) {
  Vec acc[16];
  for (int k = 0; k < 16; ++k)
    acc[k] = Vec{} + (1.0 + 1e-3 * k);
  const Vec m = Vec{} + 0.999999, s = Vec{} + 1e-7;
  for (long it = 0; it < iterations; ++it)
    for (int k = 0; k < 16; ++k)
      acc[k] = acc[k] * m + s;
  double sum = 0;
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < kWidth; ++j)
      sum += acc[k][j];
  g_sink = sum;
}
constexpr double flops_per_iteration = 16 * kWidth * 2;
}  // namespace

double measure_fma_gflops(double seconds) {
  // Calibrate the iteration count on one thread, then run it on every thread at once.
  long iterations = 1 << 16;
  for (;;) {
    const double t = now();
    fma_chains(iterations);
    if (now() - t > 0.02) break;
    iterations *= 2;
  }
  const double t_cal = [&] {
    const double t = now();
    fma_chains(iterations);
    return now() - t;
  }();
  iterations = std::max(1L, long(double(iterations) * seconds / t_cal / 3.0));
  double best = 1e300;
  int threads = 1;
  for (int rep = 0; rep < 3; ++rep) {
    const double t = now();
#pragma omp parallel
    {
      fma_chains(iterations);
#pragma omp single
      threads = omp_get_num_threads();
    }
    best = std::min(best, now() - t);
  }
  return flops_per_iteration * double(iterations) * threads / best / 1e9;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(h), v.end());
  const double upper = v[h];
  if (v.size() % 2 == 1) return upper;
  return 0.5 * (*std::max_element(v.begin(), v.begin() + std::ptrdiff_t(h)) + upper);
}

}  // namespace perf
