// Micro-benchmarks of the fluid step and its passes (MLUPS = million lattice updates per second).
// Run: build/benches/bench_fluid [--benchmark_filter=...]; OMP_NUM_THREADS sets the threads.
#include <benchmark/benchmark.h>

#include "fluid/two_phase.hpp"

namespace {

fluid::Fluid make(const benchmark::State& state) {
  const fluid::Box box(int(state.range(0)), int(state.range(1)), int(state.range(2)),
                       fluid::Face::wall, fluid::Face::wall);
  fluid::FluidParams p;
  p.pressure_drop = 1e-5;
  p.coexistence = fluid::maxwell_construction(p.phase);
  fluid::Fluid fl(box, p);
  for (int i = 0; i < 5; ++i)
    fluid::step(fl);  // non-trivial fields
  return fl;
}

void report(benchmark::State& state, const fluid::Fluid& fl) {
  state.counters["MLUPS"] = benchmark::Counter(
      double(fl.box.size()) * double(state.iterations()) / 1e6, benchmark::Counter::kIsRate);
}

void BM_FluidStep(benchmark::State& state) {
  fluid::Fluid fl = make(state);
  for (auto _ : state)
    fluid::step(fl);
  report(state, fl);
}

void BM_Derivatives(benchmark::State& state) {
  fluid::Fluid fl = make(state);
  for (auto _ : state)
    fluid::fast::compute_derivatives(fl.box, fl.params, fl.now, fl.d);
  report(state, fl);
}

void BM_ViscousForce(benchmark::State& state) {
  fluid::Fluid fl = make(state);
  for (auto _ : state)
    fluid::fast::compute_viscous_force(fl.box, fl.d);
  report(state, fl);
}

void BM_CollideStream(benchmark::State& state) {
  fluid::Fluid fl = make(state);
  for (auto _ : state)
    fluid::fast::collide_and_stream(fl.box, fl.params, fl.now, fl.d, fl.next);
  report(state, fl);
}

}  // namespace

BENCHMARK(BM_FluidStep)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Derivatives)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ViscousForce)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CollideStream)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
