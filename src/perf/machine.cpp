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

namespace {

// Units per second of probe(iterations) run on every thread at once (best of 3), the iteration
// count calibrated on one thread so that a run takes about seconds / 3.
template <class Probe>
double all_threads_rate(Probe probe, double units_per_iteration, double seconds) {
  long iterations = 1 << 10;
  for (;;) {
    const double t = now();
    probe(iterations);
    if (now() - t > 0.02) break;
    iterations *= 2;
  }
  const double t_cal = [&] {
    const double t = now();
    probe(iterations);
    return now() - t;
  }();
  iterations = std::max(1L, long(double(iterations) * seconds / t_cal / 3.0));
  double best = 1e300;
  int threads = 1;
  for (int rep = 0; rep < 3; ++rep) {
    const double t = now();
#pragma omp parallel
    {
      probe(iterations);
#pragma omp single
      threads = omp_get_num_threads();
    }
    best = std::min(best, now() - t);
  }
  return units_per_iteration * double(iterations) * threads / best;
}

constexpr int kLoadArray = 1024;  // doubles: 8 KB, in L1

#if defined(__x86_64__) && defined(__AVX__)
constexpr int kLoadsPerIteration = kLoadArray / 4;

// Each iteration loads the whole array once, 32 bytes at a time, into registers that nothing
// reads: the loads alone (an addition on each would be limited by the adder ports, 2 a cycle on
// this machine, below its 3 load ports), written as instructions so that none is dropped or merged.
__attribute__((noinline)) void load_chains(long iterations) {
  alignas(64) static thread_local double a[kLoadArray];
  for (int i = 0; i < kLoadArray; ++i)
    a[i] = 1e-9 * i;
  for (long it = 0; it < iterations; ++it)
    for (int i = 0; i < kLoadArray; i += 32)
      asm volatile(
          "vmovupd (%0), %%ymm8\n\t"
          "vmovupd 32(%0), %%ymm9\n\t"
          "vmovupd 64(%0), %%ymm10\n\t"
          "vmovupd 96(%0), %%ymm11\n\t"
          "vmovupd 128(%0), %%ymm12\n\t"
          "vmovupd 160(%0), %%ymm13\n\t"
          "vmovupd 192(%0), %%ymm14\n\t"
          "vmovupd 224(%0), %%ymm15\n\t"
          :
          : "r"(a + i)
          : "xmm8", "xmm9", "xmm10", "xmm11", "xmm12", "xmm13", "xmm14", "xmm15");
  g_sink = a[kLoadArray / 2];
}
#else
// Without AVX: 16-byte vectors added into 8 chains (a lower estimate where the adds limit).
using Load = double __attribute__((vector_size(16)));
constexpr int kLoadsPerIteration = kLoadArray / 2;

__attribute__((noinline)) void load_chains(long iterations) {
  alignas(64) static thread_local double a[kLoadArray];
  for (int i = 0; i < kLoadArray; ++i)
    a[i] = 1e-9 * i;
  Load s[8] = {};
  for (long it = 0; it < iterations; ++it) {
    const double* p = a;
    asm volatile("" : "+r"(p));  // the array may have changed: load it again
    for (int i = 0; i < kLoadArray; i += 16)
      for (int k = 0; k < 8; ++k) {
        Load v;
        __builtin_memcpy(&v, p + i + 2 * k, sizeof v);
        s[k] += v;
      }
  }
  double total = 0;
  for (const Load& v : s)
    total += v[0] + v[1];
  g_sink = total;
}
#endif

}  // namespace

double measure_fma_gflops(double seconds) {
  return all_threads_rate(fma_chains, flops_per_iteration, seconds) / 1e9;
}

double measure_load_rate(double seconds) {
  return all_threads_rate(load_chains, kLoadsPerIteration, seconds);
}

namespace {

// A cache line of values as one vector (GCC's vector extension).
template <class T>
struct LineOf;
template <>
struct LineOf<double> {
  typedef double type __attribute__((vector_size(64)));
};
template <>
struct LineOf<float> {
  typedef float type __attribute__((vector_size(64)));
};
template <class T>
using Line = typename LineOf<T>::type;

template <class T>
double stream_fields_impl(const std::vector<const T*>& in, const std::vector<T*>& out,
                          std::size_t n) {
  // A cache line of values at a time, every array at the same index together, as the kernels
  // read their fields: read array after array in blocks of 512, collide's 23 took 1.7-1.9
  // times as long on this machine (docs/performance.md, part 5 (21)).
  constexpr std::size_t kLane = 64 / sizeof(T);
  using V = Line<T>;
  const int reads = int(in.size()), writes = int(out.size());
  const T* const* const src = in.data();
  T* const* const dst = out.data();
  const double t = now();
#pragma omp parallel
  {
    const auto threads = std::size_t(omp_get_num_threads()),
               thread = std::size_t(omp_get_thread_num());
    // Contiguous ranges, split on multiples of 64 elements.
    const std::size_t i0 = n * thread / threads / 64 * 64,
                      i1 = thread + 1 == threads ? n : n * (thread + 1) / threads / 64 * 64;
    std::size_t i = i0;
    for (; i + kLane <= i1; i += kLane) {
      V acc{};
      for (int f = 0; f < reads; ++f) {
        V v;
        __builtin_memcpy(&v, src[f] + i, sizeof v);
        acc += v;
      }
      for (int j = 0; j < writes; ++j) {
        const V o = acc * T(j + 1);
        __builtin_memcpy(dst[j] + i, &o, sizeof o);
      }
    }
    for (; i < i1; ++i) {
      T acc = T(0);
      for (int f = 0; f < reads; ++f)
        acc += src[f][i];
      for (int j = 0; j < writes; ++j)
        dst[j][i] = acc * T(j + 1);
    }
  }
  return now() - t;
}

}  // namespace

double stream_fields(const std::vector<const double*>& in, const std::vector<double*>& out,
                     std::size_t n) {
  return stream_fields_impl(in, out, n);
}
double stream_fields(const std::vector<const float*>& in, const std::vector<float*>& out,
                     std::size_t n) {
  return stream_fields_impl(in, out, n);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(h), v.end());
  const double upper = v[h];
  if (v.size() % 2 == 1) return upper;
  return 0.5 * (*std::max_element(v.begin(), v.begin() + std::ptrdiff_t(h)) + upper);
}

double median_seconds(const std::function<void()>& f, int min_calls, int max_calls, double budget) {
  std::vector<double> t;
  double total = 0;
  while (int(t.size()) < max_calls && (int(t.size()) < min_calls || total < budget)) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    total += t.back();
  }
  return median(std::move(t));
}

}  // namespace perf
