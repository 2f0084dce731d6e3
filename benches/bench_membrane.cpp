// Micro-benchmarks of the membrane force computation (Eq. 3 for the energy of Eq. 2) on a
// deformed biconcave cell of D0 = 22. Run: build/benches/bench_membrane; the argument is the
// number of subdivisions n (n = 3: 258 vertices, the paper's cell; n = 5: 4098).
#include <benchmark/benchmark.h>

#include <random>

#include "membrane/energy.hpp"
#include "membrane/shape.hpp"

namespace {

void run(benchmark::State& state, double bending) {
  const membrane::Mesh mesh = membrane::octahedron_sphere(int(state.range(0)));
  const auto x0 = membrane::make_shape(mesh, membrane::Shape::biconcave, 22.0, {10.5, 28.0, 28.0});
  membrane::Moduli k;
  k.bending = bending;
  const membrane::Elasticity el = membrane::make_elasticity(mesh, x0, k);
  std::vector<membrane::Vec3> x = x0, f(x0.size());
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (auto& p : x)
    p += {u(rng), u(rng), u(rng)};
  for (auto _ : state) {
    const membrane::Energy e = membrane::compute_forces(mesh, el, x, f);
    benchmark::DoNotOptimize(e);
    benchmark::DoNotOptimize(f.data());
  }
  state.counters["vertices"] = double(x.size());
  state.counters["ns_per_vertex"] =
      benchmark::Counter(double(x.size()) * double(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// The paper's energy: E^l, E^A (local and global), E^V.
void BM_MembraneForces(benchmark::State& state) {
  run(state, 0.0);
}
// With the optional dihedral bending energy on as well.
void BM_MembraneForcesWithBending(benchmark::State& state) {
  run(state, 1e-5);
}

}  // namespace

BENCHMARK(BM_MembraneForces)->Arg(3)->Arg(5)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MembraneForcesWithBending)->Arg(3)->Arg(5)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
