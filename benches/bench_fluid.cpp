// Micro-benchmarks of the fluid step and its passes (MLUPS = million lattice updates per second).
// Run: build/benches/bench_fluid [--benchmark_filter=...]; OMP_NUM_THREADS sets the threads.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <vector>

#include "fluid/two_phase.hpp"
#include "fluid/walls.hpp"
#include "geometry/pipe.hpp"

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
      double(fl.box.nodes()) * double(state.iterations()) / 1e6, benchmark::Counter::kIsRate);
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

// The paper's constricted circular pipe in its box of 105 x 56 x 56 (rbcflow bench's pipe case:
// D = 49.6, Dmin = 19.2, Ls = 10 from x = 40), the fields after a few steps of the fluid alone.
struct PaperPipe {
  fluid::Fluid fl;
  fluid::WallForcing w;
};
PaperPipe make_paper_pipe() {
  geometry::Pipe pipe;
  pipe.size = 49.6;
  pipe.cy = pipe.cz = 27.5;
  pipe.period = 105;
  pipe.constriction = geometry::Constriction{40.0, 10.0, 19.2};
  fluid::Box box(105, 56, 56, fluid::Face::wall, fluid::Face::wall);
  box.set_dead(fluid::dead_nodes(box, pipe));
  fluid::FluidParams p;
  p.pressure_drop = 5.5e-6;
  p.coexistence = fluid::maxwell_construction(p.phase);
  PaperPipe c{fluid::Fluid(box, p),
              fluid::make_wall_forcing(box, geometry::make_wall_points(pipe, 0, 1.0), 6)};
  for (int i = 0; i < 5; ++i) {
    fluid::step(c.fl);
    fluid::apply_wall_forcing(c.w, c.fl.now);
  }
  return c;
}

// The bulk viscous force that the flux correction adds below a viscosity of 1/12 (zeta grad(div
// u), fluid/stability.hpp; zeta = 0.16 for mu = 0.03), as the reference kernel's pass of its own
// (the fast kernel folds it into its viscous force, BM_PaperPipeBulkViscosityCost): on the box
// (Args nx, ny, nz) and, with range(0) = 0, on the paper's pipe (its dead nodes).
void BM_BulkViscousForce(benchmark::State& state) {
  std::optional<PaperPipe> pipe;
  std::optional<fluid::Fluid> box;
  if (state.range(0) == 0)
    pipe.emplace(make_paper_pipe());
  else
    box.emplace(make(state));
  fluid::Fluid& fl = pipe ? pipe->fl : *box;
  for (auto _ : state)
    fluid::add_bulk_viscous_force(fl.box, 0.16, fl.d);
  report(state, fl);
}

// The paper's pipe's fluid step (no walls' forcing) without and with that bulk viscosity, in
// turn, one step each an iteration (this VM's speed moves within seconds: only steps timed side
// by side compare): counters the medians of each (ms) and of their ratio.
void BM_PaperPipeBulkViscosityCost(benchmark::State& state) {
  PaperPipe plain = make_paper_pipe(), bulk = make_paper_pipe();
  bulk.fl.params.bulk_viscosity = 0.16;
  std::vector<double> a, b, ratio;
  const auto time = [](fluid::Fluid& fl) {
    const auto t0 = std::chrono::steady_clock::now();
    fluid::step(fl);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  for (auto _ : state) {
    a.push_back(time(plain.fl));
    b.push_back(time(bulk.fl));
    ratio.push_back(b.back() / a.back());
  }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  state.counters["plain_ms"] = median(a);
  state.counters["bulk_ms"] = median(b);
  state.counters["ratio"] = median(ratio);
}

// The wall forcing of one step (Eqs. 17-24), the fluid's u left as it was after each (u* again),
// with its three parts' times as counters (ms).
void BM_WallForcing(benchmark::State& state) {
  PaperPipe c = make_paper_pipe();
  const fluid::Fields start = c.fl.now;
  double parts[3] = {0, 0, 0};
  for (auto _ : state) {
    fluid::apply_wall_forcing(c.w, c.fl.now);
    state.PauseTiming();
    c.fl.now = start;
    parts[0] += c.w.last_times.interpolation;
    parts[1] += c.w.last_times.iterations;
    parts[2] += c.w.last_times.correction;
    state.ResumeTiming();
  }
  const double per = 1e3 / double(state.iterations());
  state.counters["interp_ms"] = parts[0] * per;
  state.counters["products_ms"] = parts[1] * per;
  state.counters["spread_ms"] = parts[2] * per;
}

}  // namespace

BENCHMARK(BM_WallForcing)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BulkViscousForce)
    ->Args({0, 0, 0})
    ->Args({128, 64, 64})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_PaperPipeBulkViscosityCost)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FluidStep)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Derivatives)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ViscousForce)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CollideStream)->Args({64, 64, 64})->Args({128, 64, 64})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
