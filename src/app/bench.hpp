#pragma once
// rbcflow bench: times the phases of a step on this machine and sets each against its bound
// (bytes moved over the measured memory bandwidth, floating-point operations over the measured
// FMA peak); docs/performance.md explains the counts.
#include <iosfwd>

namespace app {

struct BenchOptions {
  int nx = 128, ny = 64, nz = 64;
  long steps = 20;
};

// Prints a table per phase and, last, one JSON object on one line. Uses the threads OpenMP has.
void run_bench(const BenchOptions& o, std::ostream& out);

}  // namespace app
