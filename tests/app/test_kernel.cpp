// The fast fluid kernel (src/fluid/kernel_fast.cpp) against the plain reference kernel
// (src/fluid/two_phase.cpp): the same results to round-off, pass by pass and over 100 whole steps
// with an interface, the pipe's immersed wall and dead nodes, box walls and a cell; and the same
// results, bit for bit, for any number of threads.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "../precision/tolerance.hpp"
#include "app/simulation.hpp"
#include "fluid/phase_field.hpp"
#include "fluid/rounding.hpp"
#include "fluid/tiles.hpp"
#include "fluid/two_phase.hpp"
#include "io/case.hpp"
#include "lattice/d3q15.hpp"
#include "membrane/vec3.hpp"

namespace {

using rbcflow_test::tolerance;

// The fast kernel against the reference over whole steps: their round-off differs and grows with
// the steps. In double 1e-12 relative (item 3 of issue 6); in single float's round-off, 5e8 times
// double's, grows alike, by how much depends on the flow: each test's single bound is about 10
// times what the single build measures there (said at each).
constexpr double steps(double in_single) {
  return tolerance(1e-12, in_single);
}
// Σφ of the two, relative: 1e-12 in double; the single build measures up to 5e-9 (each node's φ
// rounded to float at every step).
constexpr double kSumPhi = tolerance(1e-12, 5e-8);
// One pass from the same state. In double both sum a node's terms in double. In single the
// reference still does, and rounds what it stores, while the fast finite-difference passes sum
// in float (lattice/real.hpp): up to 2.8e-7 of the field's largest value apart in the cases
// below, a few float ulps (collide, in double in both, differs by 1e-7: its own bound at its
// test).
constexpr double kPass = tolerance(1e-14, 1e-6);

// Largest |a - b| over the largest |b|, of one field; infinite where a or b is NaN.
template <class A>
double relative_difference(const A& a, const A& b) {
  double diff = 0, scale = 0;
  for (std::size_t n = 0; n < a.size(); ++n) {
    if (std::isnan(double(a[n])) || std::isnan(double(b[n])))
      return std::numeric_limits<double>::infinity();
    diff = std::max(diff, std::abs(double(a[n]) - double(b[n])));
    scale = std::max(scale, std::abs(double(b[n])));
  }
  return scale > 0 ? diff / scale : diff;
}

double fields_difference(const fluid::Fields& a, const fluid::Fields& b) {
  return std::max({relative_difference(a.phi, b.phi), relative_difference(a.p, b.p),
                   relative_difference(a.ux, b.ux), relative_difference(a.uy, b.uy),
                   relative_difference(a.uz, b.uz)});
}

// As fields_difference, but each component of u judged by the largest |u_i| of all three.
double state_difference(const fluid::Fields& a, const fluid::Fields& b) {
  double du = 0, u = 0;
  for (const auto& [fa, fb] : {std::pair{&a.ux, &b.ux}, {&a.uy, &b.uy}, {&a.uz, &b.uz}}) {
    for (std::size_t n = 0; n < fa->size(); ++n) {
      du = std::max(du, std::abs(double((*fa)[n]) - double((*fb)[n])));
      u = std::max(u, std::abs(double((*fb)[n])));
    }
  }
  return std::max({relative_difference(a.phi, b.phi), relative_difference(a.p, b.p), du / u});
}

// The paper's constricted circular pipe, small: immersed wall with dead nodes outside it, box
// walls in y and z, the pressure drop across periodic x, one cell (its interface in phi, its
// forces and flagged viscosity), the flux correction on.
const char* const kPipeWithCell = R"(
[lattice]
nx = 28
ny = 20
nz = 20
[fluid]
viscosity_outer = 0.1
viscosity_inner = 0.03
viscosity_membrane = 0.05
pressure_drop = 4e-3
[boundary]
y = "wall"
z = "wall"
[pipe]
diameter = 14.0
flux_correction = true
[pipe.constriction]
start = 12.0
half_length = 5.0
min_diameter = 10.0
[[cell]]
diameter = 8.0
center = [6.0, 9.5, 9.3]
subdivisions = 2
stretch_modulus = 1e-3
local_area_modulus = 1e-3
global_area_modulus = 1e-3
volume_modulus = 1e-3
[run]
steps = 100
)";

// A drop in a channel: box walls in y, periodic z, a body force with the pressure drop, the
// exact pressure moment: the rows where populations bounce back with the body force dropped.
fluid::Fluid drop_in_channel(int nx = 20, int ny = 12, int nz = 10,
                             fluid::Face fy = fluid::Face::wall,
                             fluid::Face fz = fluid::Face::periodic) {
  const fluid::Box box(nx, ny, nz, fy, fz);
  fluid::FluidParams p;
  p.mu_outer = 0.12;
  p.mu_inner = 0.04;
  p.pressure_drop = 2e-3;
  p.body_force = {1e-5, -2e-5, 3e-5};
  p.exact_pressure_moment = true;
  p.coexistence = fluid::maxwell_construction(p.phase);
  fluid::Fluid fl(box, p);
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x) {
        const double r = std::hypot(x - 9.3, y - 5.6, z - 4.2);
        const std::size_t n = box.index(x, y, z);
        fl.now.phi[n] = fluid::interface_profile(p.coexistence, r - 3.5);
        fl.now.ux[n] = 1e-3 * std::sin(0.3 * x + 0.2 * z) * (y + 0.5) * (box.ny - 0.5 - y) / 36;
        fl.now.uy[n] = 5e-4 * std::cos(0.4 * z);
        fl.now.uz[n] = 2e-4 * std::sin(0.5 * y);
        fl.now.p[n] = 0.1 + 1e-4 * std::cos(0.2 * x);
      }
  return fl;
}

// A channel of periodic y and walls in z whose collide takes 4 tiles of rows (their edge rows
// pull from the next tile's; the tile at y = 0 from y = ny - 1).
fluid::Fluid four_tile_channel() {
  fluid::Fluid fl = drop_in_channel(120, 50, 6, fluid::Face::periodic, fluid::Face::wall);
  EXPECT_EQ(fluid::fast::collide_tiles(fl.box).count, 4);
  return fl;
}

// The same fluid stepped `steps` times by the reference kernel and by the fast one.
std::pair<fluid::Fluid, fluid::Fluid> step_both(const fluid::Fluid& start, int steps) {
  fluid::Fluid a = start, b = start;
  a.kernel = fluid::Kernel::reference;
  b.kernel = fluid::Kernel::fast;
  for (int s = 0; s < steps; ++s) {
    fluid::step(a);
    fluid::step(b);
  }
  return {std::move(a), std::move(b)};
}

// The case's simulation stepped `steps` times with the reference kernel and with the fast one.
std::pair<app::Simulation, app::Simulation> simulate_both(const io::Case& c, int steps) {
  app::Simulation a = app::make_simulation(c), b = app::make_simulation(c);
  a.fluid.kernel = fluid::Kernel::reference;
  b.fluid.kernel = fluid::Kernel::fast;
  for (int s = 0; s < steps; ++s) {
    app::time_step(a);
    app::time_step(b);
  }
  return {std::move(a), std::move(b)};
}

}  // namespace

// Rows enough for several tiles of the collide pass (their edge rows pull from the next tile's),
// periodic y (the tile at y = 0 pulls from y = ny - 1) and walls in z.
TEST(FastKernel, ManyTilesPeriodicYAgreeWithTheReference) {
  const fluid::Fluid start = four_tile_channel();
  const auto [a, b] = step_both(start, 20);
  EXPECT_LE(fields_difference(b.now, a.now), steps(4e-5));       // single: 4.1e-6
  EXPECT_GT(relative_difference(a.now.uy, start.now.uy), 1e-3);  // the steps changed the flow
}

// The rows next to a tile get the populations of the 5 directions that point into it only;
// with periodic y and ny = 3, long rows make tiles of 1 and 2 rows, and the row of the first is
// both below and above the second, pulled from along c_y = +1 and -1.
TEST(FastKernel, RowBelowAndAboveATileAgreesWithTheReference) {
  const fluid::Fluid start = drop_in_channel(900, 3, 4, fluid::Face::periodic, fluid::Face::wall);
  ASSERT_EQ(fluid::fast::collide_tiles(start.box).count, 2);
  const auto [a, b] = step_both(start, 10);
  // u_y is 20 times smaller than u_x here (7.5e-5 against 1.6e-3), and its round-off alone is
  // 1e-12 of its own size: each component is judged by the velocity's size (5e-14).
  EXPECT_LE(state_difference(b.now, a.now), steps(2.5e-5));  // single: 3.2e-6
  EXPECT_GT(relative_difference(a.now.uy, start.now.uy), 1e-3);
}

namespace {

// Each of the three passes of the fast kernel against the reference, from the same state.
void expect_passes_agree(const fluid::Fluid& fl) {
  const fluid::Box& box = fl.box;
  fluid::Derived a(box.size()), b(box.size());
  fluid::reference::compute_derivatives(box, fl.params, fl.now, a);
  fluid::fast::compute_derivatives(box, fl.params, fl.now, b);
  EXPECT_LE(relative_difference(b.chem, a.chem), kPass);
  EXPECT_LE(relative_difference(b.gx, a.gx), kPass);
  EXPECT_LE(relative_difference(b.gz, a.gz), kPass);
  EXPECT_LE(relative_difference(b.sxy, a.sxy), kPass);
  EXPECT_LE(relative_difference(b.szz, a.szz), kPass);
  EXPECT_EQ(b.mu, a.mu);
  fluid::reference::compute_viscous_force(box, a);
  fluid::fast::compute_viscous_force(box, b);
  EXPECT_LE(relative_difference(b.vx, a.vx), kPass);
  EXPECT_LE(relative_difference(b.vy, a.vy), kPass);
  EXPECT_LE(relative_difference(b.vz, a.vz), kPass);
  // The bulk of the fast viscous pass reads mu and S at the block's compile-time stride; with a
  // stride of their own (as a field too large for it gets) the pass takes them field by field,
  // node by node: the same operations, so the same values. (Where the block could not be
  // reserved, as under ulimit -v, both take the field-by-field pass: nothing to compare.)
  if (b.viscous_in.stride() == fluid::kBlockStride) {
    fluid::Derived own(box.size(), std::ptrdiff_t(box.size()) + 40);
    ASSERT_NE(own.viscous_in.stride(), fluid::kBlockStride);
    for (int j = 0; j < fluid::Derived::kViscousIn; ++j)
      std::copy(b.viscous_in.field(j), b.viscous_in.field(j) + box.size(),
                own.viscous_in.field(j));
    fluid::fast::compute_viscous_force(box, own);
    EXPECT_EQ(own.vx, b.vx);
    EXPECT_EQ(own.vy, b.vy);
    EXPECT_EQ(own.vz, b.vz);
  }
  // With a bulk viscosity the fast pass folds zeta grad(div u) into V; the reference adds it in
  // a pass of its own. zeta = 100, far above the flux correction's (at most 0.25), so that the
  // bulk term is most of V and a wrong one shows (V's own terms agree to kPass above).
  constexpr double zeta = 100;
  fluid::Derived ab = a, bb = b;
  fluid::add_bulk_viscous_force(box, zeta, ab);
  fluid::fast::compute_viscous_force(box, bb, zeta);
  // The bulk term as large as V's own terms at least, in every component.
  EXPECT_GT(relative_difference(ab.vx, a.vx), 0.5);
  EXPECT_GT(relative_difference(ab.vy, a.vy), 0.5);
  EXPECT_GT(relative_difference(ab.vz, a.vz), 0.5);
  EXPECT_LE(relative_difference(bb.vx, ab.vx), kPass);
  EXPECT_LE(relative_difference(bb.vy, ab.vy), kPass);
  EXPECT_LE(relative_difference(bb.vz, ab.vz), kPass);
  if (bb.viscous_in.stride() == fluid::kBlockStride) {  // field by field: the same bits
    fluid::Derived own(box.size(), std::ptrdiff_t(box.size()) + 40);
    for (int j = 0; j < fluid::Derived::kViscousIn; ++j)
      std::copy(b.viscous_in.field(j), b.viscous_in.field(j) + box.size(), own.viscous_in.field(j));
    fluid::fast::compute_viscous_force(box, own, zeta);
    EXPECT_EQ(own.vx, bb.vx);
    EXPECT_EQ(own.vy, bb.vy);
    EXPECT_EQ(own.vz, bb.vz);
  }
  // The fast collide leaves dead nodes alone: its output holds their state already, as in
  // fluid::step (copy_dead_state); every other node of it starts as NaN, which the pass must
  // replace (the rows' padding, no node, is neither pass's: zero in both).
  fluid::Fields ra(box.size()), rb(box.size());
  for (fluid::Field* c : {&rb.phi, &rb.p, &rb.ux, &rb.uy, &rb.uz})
    for (int z = 0; z < box.nz; ++z)
      for (int y = 0; y < box.ny; ++y)
        std::fill_n(c->begin() + std::ptrdiff_t(box.index(0, y, z)), box.nx,
                    std::numeric_limits<fluid::real>::quiet_NaN());
  fluid::Fields now = fl.now;
  fluid::copy_dead_state(box, now, rb);
  fluid::reference::collide_and_stream(box, fl.params, fl.now, a, ra);
  fluid::fast::collide_and_stream(box, fl.params, fl.now, a, rb);
  // u is a sum of 15 populations of order E p (0.1) that cancels to order 1e-3: round-off of
  // 1e-17 in the populations is 1e-14 relative in u; u_y and u_z, smaller in the drop
  // than u_x, cancel further and differ by up to 1.2e-13 of their own size (each component
  // judged by its own largest value, as fields_difference does).
  // (In single, 1e-7: a float's rounding.)
  EXPECT_LE(fields_difference(rb, ra), tolerance(2e-13, 5e-7));
  EXPECT_GT(relative_difference(ra.ux, fl.now.ux), 1e-6);  // the pass did change the fields
  // In single both round phi stochastically with the same node keys and step (fluid/rounding.hpp):
  // phi's bits agree wherever the two sums do, which a key of another node would not give (it
  // rounds the other way at about a third of the nodes).
  if constexpr (fluid::kStochasticPhi) {
    std::size_t differ = 0;
    for (std::size_t n = 0; n < box.size(); ++n)
      differ += ra.phi[n] != rb.phi[n] && !std::isnan(rb.phi[n]);
    std::printf("phi's bits differ at %zu of %zu nodes\n", differ, box.size());
    EXPECT_LT(differ, box.size() / 100);
  }
}

}  // namespace

// The fields' rows padded to a cache line (fluid::Box::px): every row of every field begins on a
// line, the padding is no node (the passes and a step leave it at 0, Σφ and the outputs leave it
// out), and indices and coordinates map one to one.
TEST(FastKernel, RowsBeginOnACacheLineAndTheirPaddingIsNoNode) {
  fluid::Fluid fl = drop_in_channel(105, 6, 5, fluid::Face::wall, fluid::Face::periodic);
  const fluid::Box& box = fl.box;
  EXPECT_EQ(box.px, 112);  // 7 lines of 8 doubles, or 16 floats
  EXPECT_EQ(box.size(), 112u * 6 * 5);
  EXPECT_EQ(box.nodes(), 105u * 6 * 5);
  EXPECT_EQ(fluid::row_pitch(106), 112);
  EXPECT_EQ(fluid::row_pitch(fluid::kRowAlign), fluid::kRowAlign);
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y) {
      EXPECT_EQ(reinterpret_cast<std::uintptr_t>(fl.now.phi.data() + box.index(0, y, z)) % 64, 0u);
      EXPECT_EQ(reinterpret_cast<std::uintptr_t>(fl.d.sxy.data() + box.index(0, y, z)) % 64, 0u);
      for (int x = 0; x < box.nx; x += 13) {
        const std::array<int, 3> at{x, y, z};
        EXPECT_EQ(box.coordinates(box.index(x, y, z)), at);
      }
    }
  for (int s = 0; s < 4; ++s)
    fluid::step(fl);
  std::size_t padding = 0;
  double sum = 0;  // by planes, as total_phi sums
  for (int z = 0; z < box.nz; ++z) {
    double plane = 0;
    for (int y = 0; y < box.ny; ++y) {
      for (int x = 0; x < box.nx; ++x)
        plane += fl.now.phi[box.index(x, y, z)];
      for (std::size_t n = box.index(box.nx, y, z); n < box.index(box.px, y, z); ++n, ++padding) {
        const fluid::Field* fields[] = {&fl.now.phi, &fl.now.p,  &fl.now.ux, &fl.next.phi,
                                        &fl.next.uz, &fl.d.chem, &fl.d.gx,   &fl.d.vz};
        for (int k = 0; k < 8; ++k)
          ASSERT_EQ((*fields[k])[n], 0.0) << "padding at " << n << ", field " << k;
      }
    }
    sum += plane;
  }
  EXPECT_EQ(padding, box.size() - box.nodes());
  EXPECT_EQ(fluid::total_phi(box, fl.now), sum);  // the nodes alone, in the same order
  const double fastest = fluid::max_speed(box, fl.now);
  fl.now.ux[box.index(box.nx, 2, 3)] = std::numeric_limits<fluid::real>::quiet_NaN();
  EXPECT_EQ(fluid::max_speed(box, fl.now), fastest);  // the padding is not looked at
  fl.now.ux[box.index(box.nx, 2, 3)] = 0;
  // The nodes' values in the order (x, y, z), and back.
  const std::vector<double> v = fluid::nodes_of(box, fl.now.ux);
  ASSERT_EQ(v.size(), box.nodes());
  EXPECT_EQ(v[1 + 105 * (2 + 6 * 3)], fl.now.ux[box.index(1, 2, 3)]);
  fluid::Field back(box.size());
  fluid::set_nodes(box, v, back);
  EXPECT_EQ(back, fl.now.ux);
}

TEST(FastKernel, EachPassAgreesWithTheReference) { expect_passes_agree(drop_in_channel()); }

// Next to the dead nodes outside a pipe the fast passes take runs of edge nodes that share a
// pattern of dead neighbours in one loop (Row::EdgeRun): whole rows along the straight pipe,
// shorter runs in the constriction. Each pass against the reference, after 30 steps of flow.
TEST(FastKernel, EachPassAgreesWithTheReferenceNextToDeadNodes) {
  const io::Case c = io::parse_case(kPipeWithCell, "kernel");
  app::Simulation sim = app::make_simulation(c);
  for (int s = 0; s < 30; ++s)
    app::time_step(sim);
  std::size_t runs = 0, longest = 0, patterns = 0, wrapped = 0;
  std::vector<std::uint16_t> seen;
  for (const fluid::Row& r : sim.fluid.box.rows) {
    for (const fluid::Row::EdgeRun& e : r.edge_runs) {
      ++runs;
      longest = std::max(longest, std::size_t(e.end - e.begin));
      if (std::find(seen.begin(), seen.end(), e.dead) == seen.end()) seen.push_back(e.dead);
    }
    wrapped += r.edge_wrap.size();
  }
  patterns = seen.size();
  // Runs of fewer than 4 nodes with no dead neighbour, in rows away from the box walls: collide
  // pulls them node by node (pull_interior's vectors are 4 nodes).
  const fluid::Box& box = sim.fluid.box;
  std::size_t short_runs = 0;
  for (int z = 1; z + 1 < box.nz; ++z)
    for (int y = 1; y + 1 < box.ny; ++y)
      for (const auto& [x0, x1] : box.row(y, z).runs)
        short_runs += x1 - x0 < 4;
  std::size_t windows = 0;
  for (const fluid::Row& r : box.rows)
    windows += r.windows.size();
  std::printf(
      "edge runs %zu (longest %zu nodes, %zu patterns), windows of short ones %zu, edge nodes "
      "at the x ends %zu, interior runs under 4 nodes %zu\n",
      runs, longest, patterns, windows, wrapped, short_runs);
  ASSERT_GT(windows, 10u);
  ASSERT_GT(short_runs, 0u);
  ASSERT_GT(runs, 10u);
  ASSERT_GT(patterns, 5u);
  ASSERT_GT(wrapped, 0u);
  expect_passes_agree(sim.fluid);
}

namespace {

// Bit i of the pattern of node (x, y, z): its neighbour along c_i carries no flow.
std::uint16_t dead_pattern(const fluid::Box& box, int x, int y, int z) {
  std::uint16_t pattern = 0;
  for (int i = 1; i < lattice::Q; ++i) {
    const int xn = (x + lattice::cx[i] + box.nx) % box.nx;
    if (box.is_dead(
            box.index(xn, box.y.neighbour(y, lattice::cy[i]), box.z.neighbour(z, lattice::cz[i]))))
      pattern = std::uint16_t(pattern | (1u << i));
  }
  return pattern;
}

// The windows' nodes back into edge runs of one node each (which every pass takes node by node).
void without_windows(fluid::Box& box) {
  for (fluid::Row& r : box.rows) {
    for (const fluid::Row::Window& w : r.windows)
      for (int j = 0; j < fluid::Row::kWindow; ++j)
        if (w.dead[j] != fluid::Row::kNotInWindow)
          r.edge_runs.push_back({w.x + j, w.x + j + 1, w.dead[j]});
    r.windows.clear();
  }
}

}  // namespace

// Where the constriction's wall crosses the rows, most edge nodes are runs of 1 or 2 nodes, each
// of another pattern: the fast kernel takes those (runs shorter than Row::kWindow) in windows of
// 8 consecutive nodes, lane by lane. Every edge node is in exactly one of a long edge run, a
// window's lanes and the nodes at the periodic x ends, with its own pattern; a window lies in
// [1, nx - 1), where its lanes' neighbours along x are in the row. A row too short for a window
// keeps its short runs.
TEST(FastKernel, WindowsHoldEachShortEdgeRunNodeOnceWithItsPattern) {
  const io::Case c = io::parse_case(kPipeWithCell, "kernel");
  const app::Simulation sim = app::make_simulation(c);
  const fluid::Box& box = sim.fluid.box;
  std::size_t windows = 0, in_windows = 0, edge = 0;
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y) {
      const fluid::Row& r = box.row(y, z);
      std::vector<int> seen(std::size_t(box.nx), 0);
      for (const fluid::Row::EdgeRun& e : r.edge_runs) {
        EXPECT_GE(e.end - e.begin, fluid::Row::kWindow);
        for (int x = e.begin; x < e.end; ++x) {
          ++seen[std::size_t(x)];
          EXPECT_EQ(e.dead, dead_pattern(box, x, y, z));
        }
      }
      for (const fluid::Row::EdgeRun& e : r.edge_wrap)
        ++seen[std::size_t(e.begin)];
      for (const fluid::Row::Window& w : r.windows) {
        ++windows;
        EXPECT_GE(w.x, 1);
        EXPECT_LE(w.x + fluid::Row::kWindow, box.nx - 1);
        for (int j = 0; j < fluid::Row::kWindow; ++j) {
          if (w.dead[j] == fluid::Row::kNotInWindow) continue;
          ++seen[std::size_t(w.x + j)];
          ++in_windows;
          EXPECT_EQ(w.dead[j], dead_pattern(box, w.x + j, y, z));
        }
      }
      for (const int x : r.edge) {
        ++edge;
        EXPECT_EQ(seen[std::size_t(x)], 1) << "edge node (" << x << ", " << y << ", " << z << ")";
        seen[std::size_t(x)] = 0;
      }
      EXPECT_EQ(std::count(seen.begin(), seen.end(), 0), box.nx);  // no other node
    }
  std::printf("%zu windows hold %zu of the %zu edge nodes\n", windows, in_windows, edge);
  EXPECT_GT(windows, 10u);
  EXPECT_GT(in_windows, windows);  // some windows hold more than one node
  // Rows of 9 nodes hold no window of 8 within [1, 8): their short runs stay runs.
  fluid::Box narrow(9, 12, 12, fluid::Face::wall, fluid::Face::wall);
  std::vector<unsigned char> dead(narrow.size(), 0);
  for (int z = 0; z < narrow.nz; ++z)
    for (int y = 0; y < narrow.ny; ++y)
      for (int x = 0; x < narrow.nx; ++x)
        dead[narrow.index(x, y, z)] = std::hypot(y - 5.5, z - 5.5) > 3.0 + 0.4 * x;
  narrow.set_dead(dead);
  std::size_t short_runs = 0;
  for (const fluid::Row& r : narrow.rows) {
    EXPECT_TRUE(r.windows.empty());
    for (const fluid::Row::EdgeRun& e : r.edge_runs)
      short_runs += e.end - e.begin < fluid::Row::kWindow;
  }
  EXPECT_GT(short_runs, 0u);
}

// The windows' vectors give each pass's node-by-node values, bit for bit: the same pipe with its
// windows' nodes as runs of one node (node by node) against the windows, the derivatives, the
// viscous force and collide (with a body force), after 30 steps of flow.
TEST(FastKernel, WindowsGiveTheNodeByNodeValues) {
  const io::Case c = io::parse_case(kPipeWithCell, "kernel");
  app::Simulation sim = app::make_simulation(c);
  for (int s = 0; s < 30; ++s)
    app::time_step(sim);
  const fluid::Fluid& fl = sim.fluid;
  fluid::Box nodes = fl.box;
  without_windows(nodes);
  std::size_t moved = 0;
  for (const fluid::Row& r : nodes.rows)
    for (const fluid::Row::EdgeRun& e : r.edge_runs)
      moved += e.end - e.begin == 1;
  ASSERT_GT(moved, 50u);
  fluid::FluidParams params = fl.params;  // with a body force, which a bounced-back g lacks
  params.body_force = {1e-5, -2e-5, 3e-5};
  const fluid::Box* boxes[2] = {&fl.box, &nodes};
  std::vector<fluid::Derived> d;
  std::vector<fluid::Fields> next;
  for (const fluid::Box* box : boxes) {
    d.emplace_back(box->size());
    fluid::fast::compute_derivatives(*box, fl.params, fl.now, d.back());
    fluid::fast::compute_viscous_force(*box, d.back());
    next.emplace_back(box->size());
    fluid::Fields now = fl.now;
    fluid::copy_dead_state(*box, now, next.back());
    fluid::fast::collide_and_stream(*box, params, fl.now, d.back(), next.back());
  }
  std::size_t differ = 0;
  for (std::size_t n = 0; n < fl.box.size(); ++n) {
    for (auto field :
         {&fluid::Derived::sxx, &fluid::Derived::syy, &fluid::Derived::szz, &fluid::Derived::sxy,
          &fluid::Derived::sxz, &fluid::Derived::syz, &fluid::Derived::mu})
      differ += (d[0].*field)[n] != (d[1].*field)[n];
    for (auto field :
         {&fluid::Derived::gx, &fluid::Derived::gy, &fluid::Derived::gz, &fluid::Derived::chem,
          &fluid::Derived::vx, &fluid::Derived::vy, &fluid::Derived::vz})
      differ += (d[0].*field)[n] != (d[1].*field)[n];
  }
  EXPECT_EQ(differ, 0u);
  for (auto field : {&fluid::Fields::phi, &fluid::Fields::p, &fluid::Fields::ux, &fluid::Fields::uy,
                     &fluid::Fields::uz})
    EXPECT_EQ(next[0].*field, next[1].*field);
  EXPECT_GT(relative_difference(next[0].uz, fl.now.uz), 1e-6);  // the pass did change u
}

// The bulk of the finite-difference passes (4 nodes at a time in short vectors: phi_block_run,
// velocity_block_run, viscous_block_run) gives the values that the node-by-node code gives:
// the same operations in the same order. The nodes at x = 0 and nx - 1 of a periodic box are
// taken node by node; the fields turned along x by s put the nodes x = nx - s and nx - 1 - s
// there, which the unturned box takes in the bulk (in the rows next to the box walls too,
// where u has a sign). grad phi, chem, mu, S and V equal, bit for bit, at every node (nx even:
// the turns s = 1, 3, ... take each x once). A few nodes have phi beyond the two phases', so
// that the viscosity's clamp takes both of its ends.
namespace {

void expect_bulk_gives_the_node_values(fluid::Fluid fl) {
  const fluid::Box& box = fl.box;
  ASSERT_EQ(box.nx % 2, 0);
  const fluid::Coexistence& c = fl.params.coexistence;
  for (int x = 3; x < box.nx; x += 5) {
    fl.now.phi[box.index(x, 4, 3)] = c.phi_min - 0.01;
    fl.now.phi[box.index(x, 7, 5)] = c.phi_max + 0.01;
  }
  auto turned = [&](const auto& field, int s) {
    auto out = field;
    for (int z = 0; z < box.nz; ++z)
      for (int y = 0; y < box.ny; ++y)
        for (int x = 0; x < box.nx; ++x)
          out[box.index((x + s) % box.nx, y, z)] = field[box.index(x, y, z)];
    return out;
  };
  fluid::Derived bulk(box.size());
  // Where the block could not be reserved (ulimit -v) the viscous pass is node by node in both.
  if (bulk.viscous_in.stride() != fluid::kBlockStride)
    std::printf("the block of mu and S not reserved: V compared node by node with itself\n");
  fluid::fast::compute_derivatives(box, fl.params, fl.now, bulk);
  fluid::fast::compute_viscous_force(box, bulk);
  std::size_t compared = 0, differ = 0;
  for (int s = 1; s < box.nx; s += 2) {  // x' = 0 and nx - 1: x = nx - s and nx - 1 - s
    fluid::Fields now = fl.now;
    for (auto field : {&fluid::Fields::phi, &fluid::Fields::p, &fluid::Fields::ux,
                       &fluid::Fields::uy, &fluid::Fields::uz})
      now.*field = turned(fl.now.*field, s);
    fluid::Derived ends(box.size());
    fluid::fast::compute_derivatives(box, fl.params, now, ends);
    fluid::fast::compute_viscous_force(box, ends);
    for (int z = 0; z < box.nz; ++z)
      for (int y = 0; y < box.ny; ++y)
        for (const int x : {box.nx - s, box.nx - 1 - s}) {
          const std::size_t n = box.index(x, y, z), m = box.index((x + s) % box.nx, y, z);
          ++compared;
          for (auto field : {&fluid::Derived::sxx, &fluid::Derived::syy, &fluid::Derived::szz,
                             &fluid::Derived::sxy, &fluid::Derived::sxz, &fluid::Derived::syz,
                             &fluid::Derived::mu})
            differ += (ends.*field)[m] != (bulk.*field)[n];
          for (auto field : {&fluid::Derived::gx, &fluid::Derived::gy, &fluid::Derived::gz,
                             &fluid::Derived::chem, &fluid::Derived::vx, &fluid::Derived::vy,
                             &fluid::Derived::vz})
            differ += (ends.*field)[m] != (bulk.*field)[n];
        }
  }
  EXPECT_EQ(compared, box.nodes());  // every node, the bulk's among them
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(relative_difference(bulk.sxy, fluid::Derived(box.size()).sxy), 0.0);  // not all 0
}

}  // namespace

TEST(FastKernel, VectorBulkGivesTheNodeByNodeValues) {
  expect_bulk_gives_the_node_values(drop_in_channel());
}

// Rows of 138 nodes: the viscous bulk's 136 in 2 blocks of 68 (kColumnBlock = 128), each with
// 70 columns, the last vector of columns and of nodes taken again where 4 does not divide them.
TEST(FastKernel, VectorBulkInBlocksGivesTheNodeByNodeValues) {
  expect_bulk_gives_the_node_values(drop_in_channel(138, 8, 6));
}

// Periodic y in one tile of all the rows: collide copies the tile's first and last rows into
// the slots beside it, which its interior pull reads across the periodic boundary.
TEST(FastKernel, EachPassAgreesWithTheReferenceInOneTilePeriodicInY) {
  const fluid::Fluid fl = drop_in_channel(20, 12, 10, fluid::Face::periodic, fluid::Face::wall);
  ASSERT_EQ(fluid::fast::collide_tiles(fl.box).count, 1);
  expect_passes_agree(fl);
}

// Long rows cut the collide pass into tiles of 2 rows, so that the rows beside a tile (which
// hold 5 populations only) lie next to the pipe's dead nodes and its edge runs.
TEST(FastKernel, LongConstrictedPipeInSmallTilesAgreesWithTheReference) {
  const io::Case c = io::parse_case(R"(
[lattice]
nx = 900
ny = 14
nz = 14
[fluid]
viscosity_outer = 0.1
viscosity_inner = 0.03
pressure_drop = 2e-2
[boundary]
y = "wall"
z = "wall"
[pipe]
diameter = 8.0
[pipe.constriction]
start = 120.0
half_length = 30.0
min_diameter = 5.0
)",
                                    "kernel");
  const auto [a, b] = simulate_both(c, 10);
  EXPECT_EQ(fluid::fast::collide_tiles(a.fluid.box).largest, 2);
  ASSERT_FALSE(a.fluid.box.dead.empty());
  // single: 2.0e-7 (the finite differences summed in float)
  EXPECT_LE(fields_difference(b.fluid.now, a.fluid.now), steps(2e-6));
  EXPECT_GT(fluid::max_speed(a.fluid.box, a.fluid.now), 1e-5);  // the pipe flows
}

TEST(FastKernel, DropInChannelOver100StepsAgreesWithTheReference) {
  const auto [a, b] = step_both(drop_in_channel(), 100);
  EXPECT_LE(fields_difference(b.now, a.now), steps(5e-4));  // single: 8.0e-5
  EXPECT_NEAR(fluid::total_phi(b), fluid::total_phi(a), kSumPhi * fluid::total_phi(a));
}

TEST(FastKernel, PipeWithCellOver100StepsAgreesWithTheReference) {
  const auto [a, b] = simulate_both(io::parse_case(kPipeWithCell, "kernel"), 100);
  ASSERT_TRUE(a.walls.has_value());
  ASSERT_FALSE(a.fluid.box.dead.empty());
  const double d = fields_difference(b.fluid.now, a.fluid.now);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", d);
  RecordProperty("relative_difference", buf);
  EXPECT_LE(d, steps(2e-6));  // single: 2.0e-7
  double dx = 0;
  for (std::size_t j = 0; j < a.membranes.cells[0].x.size(); ++j)
    dx = std::max(dx, membrane::norm(b.membranes.cells[0].x[j] - a.membranes.cells[0].x[j]));
  EXPECT_LE(dx, tolerance(1e-12, 1e-7));  // lattice units; single measures 6e-9
  // The fast kernel wrote the dead nodes' derived values once (Derived::dead_derivatives): after
  // 100 steps they are still the reference's, written every step.
  const fluid::Box& box = a.fluid.box;
  double dead_chem = 0, dead_mu = 0;
  std::size_t dead = 0;
  for (std::size_t n = 0; n < box.size(); ++n) {
    if (!box.is_dead(n)) continue;
    ++dead;
    dead_chem = std::max(dead_chem, std::abs(double(b.fluid.d.chem[n]) - a.fluid.d.chem[n]));
    dead_mu = std::max(dead_mu, std::abs(double(b.fluid.d.mu[n]) - a.fluid.d.mu[n]));
  }
  ASSERT_GT(dead, 100u);
  EXPECT_LE(dead_chem, 1e-15);
  EXPECT_LE(dead_mu, 1e-15);
  // Not two zeros compared: the fast kernel did write them (the dead corner has mu_A).
  ASSERT_TRUE(box.is_dead(box.index(0, 0, 0)));
  EXPECT_NE(b.fluid.d.mu[box.index(0, 0, 0)], 0.0);
  // The cell moved: the comparison is of a flow, not of a fluid at rest.
  EXPECT_GT(std::abs(a.fluid.now.ux[a.fluid.box.index(6, 10, 10)]), 1e-4);
}

// The pipe with its cell below the flux correction's viscosity bound, outer 0.05: the fast kernel
// folds the bulk viscous force (zeta = 0.1) into its viscous force, the reference adds it in a
// pass of its own (fluid::add_bulk_viscous_force).
TEST(FastKernel, PipeWithBulkViscosityOver100StepsAgreesWithTheReference) {
  io::Case c = io::parse_case(kPipeWithCell, "kernel", {"fluid.viscosity_outer=0.05"});
  const auto [a, b] = simulate_both(c, 100);
  ASSERT_NEAR(a.fluid.params.bulk_viscosity, 0.1, 1e-15);
  ASSERT_EQ(b.fluid.params.bulk_viscosity, a.fluid.params.bulk_viscosity);
  EXPECT_LE(fields_difference(b.fluid.now, a.fluid.now), steps(2e-6));
  EXPECT_GT(std::abs(a.fluid.now.ux[a.fluid.box.index(6, 10, 10)]), 1e-4);
  // The bulk term changed the flow by far more than the two kernels differ: the fast kernel
  // without it is 10 times the tolerance away.
  app::Simulation none = app::make_simulation(c);
  none.fluid.params.bulk_viscosity = 0;
  for (int s = 0; s < 100; ++s)
    app::time_step(none);
  EXPECT_GT(fields_difference(none.fluid.now, b.fluid.now), 10 * steps(2e-6));
}

// The fast collide does not write dead nodes (Fluid::dead_state_in_both): both of its buffers
// hold their state from the first step on, as the reference's, which writes it every step. After
// an odd number of steps, so that a buffer that missed it would show (the buffers swap).
TEST(FastKernel, DeadNodesHoldTheirStateInBothBuffers) {
  const auto [a, b] = simulate_both(io::parse_case(kPipeWithCell, "kernel"), 7);
  const fluid::Box& box = a.fluid.box;
  std::size_t dead = 0, differ = 0;
  for (std::size_t n = 0; n < box.size(); ++n) {
    if (!box.is_dead(n)) continue;
    ++dead;
    for (const auto* pair : {&a.fluid.now, &a.fluid.next}) {
      const fluid::Fields& ref = *pair;
      const fluid::Fields& fast = pair == &a.fluid.now ? b.fluid.now : b.fluid.next;
      differ += ref.phi[n] != fast.phi[n] || ref.p[n] != fast.p[n] || fast.ux[n] != 0.0 ||
                fast.uy[n] != 0.0 || fast.uz[n] != 0.0;
    }
  }
  ASSERT_GT(dead, 100u);
  EXPECT_EQ(differ, 0u);
  EXPECT_NE(b.fluid.next.phi[box.index(0, 0, 0)], 0.0);  // the state, not zeros compared
  EXPECT_NEAR(fluid::total_phi(b.fluid), fluid::total_phi(a.fluid),
              kSumPhi * fluid::total_phi(a.fluid));
}

// Collide's tiles of rows at the paper's size and at the bench's: 4 of 14 and 16 rows (3 planes of
// a tile's populations and the rows beside it, 1.7 and 1.9 MB), 2 for each of 2 threads.
TEST(FastKernel, CollideTilesAtThePapersSizeAndTheBenchsHold14And16Rows) {
  const fluid::Tiles paper =
      fluid::fast::collide_tiles(fluid::Box(105, 56, 56, fluid::Face::wall, fluid::Face::wall));
  EXPECT_EQ(paper.count, 4);
  EXPECT_EQ(paper.largest, 14);
  const fluid::Tiles bench =
      fluid::fast::collide_tiles(fluid::Box(128, 64, 64, fluid::Face::wall, fluid::Face::wall));
  EXPECT_EQ(bench.count, 4);
  EXPECT_EQ(bench.largest, 16);
}

// Every pass gives each of 1, 2 or 3 threads the same planes, floor(k nz / threads) to
// floor((k + 1) nz / threads), and all the rows of them, at the paper's size and the bench's:
// phi's, u's and the viscous force's blocks (FdBlocks, their stencils' 1, 3 and 7 fields of the
// build's precision a node) and collide's. So the fields a thread writes in one pass are the ones
// it reads in the next, from its own core's caches (docs/performance.md, part 5 (30)).
TEST(FastKernel, EveryPassGivesEachThreadTheSamePlanes) {
  for (const auto& [nx, ny, nz] : {std::array{105, 56, 56}, std::array{128, 64, 64}})
    for (int threads : {1, 2, 3}) {
      const fluid::Tiles collide =
          fluid::fast::collide_tiles(fluid::Box(nx, ny, nz, fluid::Face::wall, fluid::Face::wall));
      std::vector<fluid::Blocks> passes{
          fluid::Blocks(collide, fluid::collide_chunks(nz, collide.count, threads))};
      for (int fields : {1, 3, 7}) {  // the stencils' fields: phi; u; mu and S
        const double bytes = double(fields * sizeof(fluid::real));
        passes.push_back(fluid::FdBlocks(nx, ny, nz, bytes, threads));
      }
      for (const fluid::Blocks& b : passes)
        for (int k = 0; k < threads; ++k) {
          const fluid::ThreadShare s = fluid::thread_share(b.count(), threads, k);
          ASSERT_EQ(s.end - s.begin, b.tiles.count) << nx << ", thread " << k;
          EXPECT_EQ(b.tiles.begin(b.tile(s.begin)), 0);
          EXPECT_EQ(b.tiles.end(b.tile(s.end - 1)), ny);
          for (int blk = s.begin; blk < s.end; ++blk) {
            EXPECT_EQ(b.chunks.begin(b.chunk(blk)), k * nz / threads);
            EXPECT_EQ(b.chunks.end(b.chunk(blk)), (k + 1) * nz / threads);
          }
        }
    }
}

// 1, 2 and 3 threads: the pipe's collide in one tile of rows cut into 1, 2 and 3 chunks of planes;
// the channel's (nz = 6, too thin for a chunk a thread) in 4 tiles (1, 1 and 3 chunks), the
// threads sharing 4 or 12 blocks.
TEST(FastKernel, ResultsAreTheSameForAnyNumberOfThreads) {
  const io::Case c = io::parse_case(kPipeWithCell, "kernel");
  const int threads = omp_get_max_threads();
  std::vector<app::Simulation> sims;
  std::vector<fluid::Fluid> channels;
  const fluid::Fluid channel = four_tile_channel();
  sims.reserve(3);
  channels.reserve(3);
  for (int t = 1; t <= 3; ++t) {
    omp_set_num_threads(t);
    sims.push_back(app::make_simulation(c));
    channels.push_back(channel);
    for (int s = 0; s < 20; ++s) {
      app::time_step(sims.back());
      if (s < 5) fluid::step(channels.back());
    }
  }
  omp_set_num_threads(threads);
  ASSERT_EQ(fluid::fast::collide_tiles(sims[0].fluid.box).count, 1);
  // The pipe's straight stretch has the walls' runs of points and stretches of nodes (with the
  // flux correction's G kept at the nodes).
  ASSERT_TRUE(sims[0].walls.has_value());
  EXPECT_GT(sims[0].walls->separable.run_index.size(), 100u);
  EXPECT_GT(sims[0].walls->stretches.nodes(), 100u);
  for (int t = 2; t <= 3; ++t) {
    const app::Simulation& one = sims[0];
    const app::Simulation& other = sims[std::size_t(t - 1)];
    EXPECT_EQ(one.fluid.now.phi, other.fluid.now.phi) << t << " threads";
    EXPECT_EQ(one.fluid.now.p, other.fluid.now.p) << t << " threads";
    EXPECT_EQ(one.fluid.now.ux, other.fluid.now.ux) << t << " threads";
    EXPECT_EQ(one.fluid.now.uz, other.fluid.now.uz) << t << " threads";
    EXPECT_EQ(one.membranes.cells[0].x, other.membranes.cells[0].x) << t << " threads";
    for (auto f : {&fluid::Fields::phi, &fluid::Fields::p, &fluid::Fields::ux,
                          &fluid::Fields::uy, &fluid::Fields::uz})
      EXPECT_EQ(channels[0].now.*f, channels[std::size_t(t - 1)].now.*f) << t << " threads";
  }
  EXPECT_GT(relative_difference(channels[0].now.uy, channel.now.uy), 1e-3);  // it stepped
  omp_set_num_threads(1);
  const double s1 = fluid::total_phi(sims[1].fluid);
  omp_set_num_threads(2);
  const double s2 = fluid::total_phi(sims[1].fluid);
  omp_set_num_threads(threads);
  EXPECT_EQ(s1, s2);  // sums in a fixed order
}
