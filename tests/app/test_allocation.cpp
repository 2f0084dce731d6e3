// The time step allocates no memory once running (issue 6, item 4: no per-step allocation): the
// paper's constricted pipe with a cell, scaled down, counted by replacing operator new in this
// test executable.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "app/simulation.hpp"
#include "io/case.hpp"

namespace {
std::atomic<long> allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

TEST(TimeStep, AllocatesNothingOnceRunning) {
  const io::Case c = io::parse_case(
      "[lattice]\nnx = 32\nny = 22\nnz = 22\n[fluid]\nviscosity_outer = 3.93e-2\n"
      "viscosity_inner = 9.42e-3\nviscosity_membrane = 9.42e-3\npressure_drop = 1e-4\n"
      "[boundary]\ny = \"wall\"\nz = \"wall\"\n[pipe]\ndiameter = 16.0\n"
      "[pipe.constriction]\nstart = 12.0\nhalf_length = 4.0\nmin_diameter = 10.0\n"
      "[[cell]]\ndiameter = 7.0\ncenter = [6.5, 10.5, 10.5]\nsubdivisions = 2\n"
      "stretch_modulus = 2e-4\nlocal_area_modulus = 2e-4\nglobal_area_modulus = 2e-4\n"
      "volume_modulus = 2e-4\n",
      "alloc");
  app::Simulation sim = app::make_simulation(c);
  for (int s = 0; s < 3; ++s)  // the buffers take their sizes
    app::time_step(sim);
  const long before = allocations.load();
  for (int s = 0; s < 5; ++s)
    app::time_step(sim);
  EXPECT_EQ(allocations.load() - before, 0) << "allocations in 5 steps";
}
