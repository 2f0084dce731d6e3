#pragma once
// What this machine can do: memory bandwidth (STREAM-like copy and triad) and the double-precision
// FMA peak, measured on the spot, so that a kernel's speed can be set against its bound.
#include <cstddef>
#include <functional>
#include <vector>

namespace perf {

struct Bandwidth {
  double copy_gbs = 0;   // a[i] = b[i]: 16 bytes per element (write-allocate not counted)
  double triad_gbs = 0;  // a[i] = b[i] + s c[i]: 24 bytes per element (write-allocate not counted)
};

// Best of `repeats` passes over arrays of `bytes_per_array` bytes each (large enough to leave
// every cache), with the threads OpenMP has now (static schedule, first touch by the same threads).
Bandwidth measure_bandwidth(std::size_t bytes_per_array = std::size_t(1) << 28, int repeats = 5);

// Double-precision GFLOP/s of independent fused multiply-adds (2 flops each) from registers, with
// the widest vectors this build targets (AVX-512 with -march=native on this machine), every thread.
double measure_fma_gflops(double seconds = 0.2);

// The vector width in doubles the FMA probe used (8: AVX-512, 4: AVX2, 1: scalar).
int fma_vector_doubles();

// Loads per second from L1, all threads together: independent loads of 32 bytes into registers
// (with AVX on x86-64; otherwise 16-byte loads each added into one of 8 chains, a lower estimate).
// A load of 4, 8 or 32 bytes is one load instruction each; this is the rate at which a kernel that
// gathers from cache (the wall's point operator) can issue them.
double measure_load_rate(double seconds = 0.1);

// Seconds of one pass over n elements of each array that reads every array of `in` once and
// writes every array of `out` once, out_j[i] = (j + 1) (in_0[i] + in_1[i] + ...): the memory
// traffic of a kernel that reads and writes these arrays, without its arithmetic. rbcflow bench
// times the fluid passes' own fields so, to tell how near each pass runs to the time its
// streams alone take on this machine (docs/performance.md). A cache line of every array at a
// time, all at the same index, as the kernels read them; all threads, each a contiguous range.
// `in` may be empty (the outputs then hold zeros).
double stream_fields(const std::vector<const double*>& in, const std::vector<double*>& out,
                     std::size_t n);
double stream_fields(const std::vector<const float*>& in, const std::vector<float*>& out,
                     std::size_t n);

// The median of v (the mean of the two middle values for an even count; 0 for none). rbcflow
// bench reports every phase's time per step as the median over its steps: on a shared machine
// steps are slowed by other work (here the steps of one run spread by 20-40 %, a few by more),
// and the median is less moved by the slowest of them than the mean.
double median(std::vector<double> v);

// The median of the seconds calls of f take, each timed on its own: min_calls of them, then more
// until `budget` seconds have passed in all or max_calls are made. rbcflow check times a case's
// steps so: a few steps slowed by another process on the cores (by up to 140 times here,
// two OpenMP threads sharing two cores with a third process) do not set its time estimate.
double median_seconds(const std::function<void()>& f, int min_calls, int max_calls, double budget);

}  // namespace perf
