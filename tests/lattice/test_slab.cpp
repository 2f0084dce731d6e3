// The box split into slabs along x (lattice::Slab, fluid::Box of a slab, the IBM stencils of a
// slab): what the MPI runs rely on, checked in one process. tests/CMakeLists.txt runs the split
// runs themselves (mpirun, 1 to 3 ranks).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fluid/grid.hpp"
#include "fluid/walls.hpp"
#include "geometry/pipe.hpp"
#include "ibm/kernels.hpp"
#include "lattice/slab.hpp"

TEST(Slab, SplitsEvenlyAndMapsBothWays) {
  const lattice::Slab s = lattice::split_x(10, 3, 1);  // 4, 3, 3 planes
  EXPECT_EQ(s.begin, (std::vector<int>{0, 4, 7, 10}));
  EXPECT_EQ(s.first, 4);
  EXPECT_EQ(s.count, 3);
  EXPECT_EQ(s.local(4), 1);   // local 0 is the ghost
  EXPECT_EQ(s.local(6), 3);
  EXPECT_EQ(s.local(7), -1);  // the next slab's
  EXPECT_EQ(s.local(14), 1);  // periodic
  EXPECT_EQ(s.global(0), 3);  // the ghost planes are the neighbours' planes
  EXPECT_EQ(s.global(4), 7);
  EXPECT_EQ(lattice::split_x(10, 3, 2).global(4), 0);  // the last slab's upper ghost wraps
  for (int g = -10; g < 20; ++g)
    EXPECT_EQ(s.owner(g), ((g % 10) + 10) % 10 < 4 ? 0 : (((g % 10) + 10) % 10 < 7 ? 1 : 2));
}

TEST(Slab, BoxRowsHoldTheOwnedPlanesOnly) {
  const lattice::Slab s = lattice::split_x(12, 2, 1);
  fluid::Box box(s, 8, 8, fluid::Face::wall, fluid::Face::wall);
  EXPECT_EQ(box.nx, 8);  // 6 owned + 2 ghosts
  EXPECT_EQ(box.nx_global(), 12);
  ASSERT_EQ(box.row(3, 3).runs.size(), 1u);
  EXPECT_EQ(box.row(3, 3).runs[0], (std::pair<int, int>{1, 7}));
  EXPECT_EQ(box.live_nodes(), 6u * 8 * 8);
  EXPECT_EQ(box.owned_x(6), 1);
  EXPECT_EQ(box.owned_x(0), -1);  // slab 0's
  EXPECT_EQ(box.owned_x(-1), 6);  // periodic: global 11
}

namespace {

// u(x) = a smooth periodic function of the global node, on the whole box or on a slab.
void fill(const ibm::Grid& g, int nxw, std::vector<lattice::real>& u) {
  u.assign(std::size_t(g.nx) * g.ny * g.nz, 0.0);
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        const int gx = g.slab.global(x);
        u[g.index(x, y, z)] = std::sin(2 * M_PI * gx / nxw) + 0.1 * y - 0.03 * z * y;
      }
}

}  // namespace

// The slabs' shares of an interpolation add up to the whole box's, for points next to a slab
// boundary and across the periodic one, with both stencil forms; spreading puts each node's
// force on the slab that owns it.
TEST(Slab, InterpolationSharesAddUpAndSpreadingStaysOwned) {
  const int nxw = 30, n = 12;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(-1.0, 31.0), uyz(3.0, 8.0);
  std::vector<double> x, y, z;
  for (int k = 0; k < 40; ++k) {
    x.push_back(ux(rng));
    y.push_back(uyz(rng));
    z.push_back(uyz(rng));
  }
  for (int k = 0; k < 24; ++k) {  // a line along x across the slabs' boundaries: runs in each
    x.push_back(3.0 + k);
    y.push_back(5.5);
    z.push_back(6.2);
  }
  ibm::Grid whole;
  whole.nx = nxw;
  whole.ny = whole.nz = n;
  std::vector<lattice::real> uw;
  fill(whole, nxw, uw);
  const ibm::Stencil sw = ibm::build_stencil(whole, x, y, z, ibm::Kernel::peskin4);
  std::vector<double> at_whole(x.size()), zero(x.size(), 0.0);
  ibm::interpolate(sw, {{uw.data(), uw.data(), uw.data()}},
                   {{at_whole.data(), zero.data(), zero.data()}});
  std::vector<double> sum(x.size(), 0.0), sum_sep(x.size(), 0.0);
  std::size_t reached = 0;
  for (int r = 0; r < 3; ++r) {
    ibm::Grid g = whole;
    g.slab = lattice::split_x(nxw, 3, r);
    g.nx = g.slab.count + 2;
    std::vector<lattice::real> u;
    std::vector<double> part(x.size()), part_sep(x.size()), scratch(x.size());
    fill(g, nxw, u);
    // The ghost planes (another slab's nodes) NaN: neither stencil form may read them, and the
    // separable form's points with another slab's nodes load their value at local x = 0, the
    // lane cleared.
    for (int zz = 0; zz < g.nz; ++zz)
      for (int yy = 0; yy < g.ny; ++yy)
        u[g.index(0, yy, zz)] = u[g.index(g.nx - 1, yy, zz)] = std::nan("");
    const ibm::Stencil s = ibm::build_stencil(g, x, y, z, ibm::Kernel::peskin4);
    ibm::interpolate(s, {{u.data(), u.data(), u.data()}},
                     {{part.data(), scratch.data(), scratch.data()}});
    const ibm::SeparableStencil sep = ibm::build_separable_stencil(g, x, y, z);
    EXPECT_GE(sep.run_index.size(), 4u) << "slab " << r;  // the line's points inside the slab
    ibm::interpolate(sep, {{u.data(), u.data(), u.data()}},
                     {{part_sep.data(), scratch.data(), scratch.data()}});
    for (std::size_t k = 0; k < x.size(); ++k) {
      sum[k] += part[k];
      sum_sep[k] += part_sep[k];
    }
    for (std::size_t node : s.nodes) {  // never a ghost
      const int lx = int(node % std::size_t(g.nx));
      EXPECT_GE(lx, 1);
      EXPECT_LE(lx, g.slab.count);
    }
    reached += s.nodes.size();
  }
  EXPECT_EQ(reached, sw.nodes.size());  // each node on exactly one slab
  for (std::size_t k = 0; k < x.size(); ++k) {
    EXPECT_NEAR(sum[k], at_whole[k], 1e-14) << k;
    EXPECT_NEAR(sum_sep[k], at_whole[k], 1e-14) << k;
  }
}

// Every wall point lands on the slabs its kernel reaches, and exactly those that reach two are
// numbered as shared, in the same order on every slab.
TEST(Slab, WallPointsGoToTheSlabsTheyReach) {
  geometry::Pipe pipe;
  pipe.size = 10;
  pipe.cy = pipe.cz = 7.5;
  pipe.period = 24;
  const geometry::WallPoints all = geometry::make_wall_points(pipe, 0, 0.8);
  fluid::Box whole(24, 16, 16, fluid::Face::wall, fluid::Face::wall);
  whole.set_dead(fluid::dead_nodes(whole, pipe));
  const fluid::WallForcing w = fluid::make_wall_forcing(whole, all, 6);
  std::size_t held = 0, shared_held = 0, shared_count = 0;
  for (int r = 0; r < 2; ++r) {
    fluid::Box box(lattice::split_x(24, 2, r), 16, 16, fluid::Face::wall, fluid::Face::wall);
    box.set_dead(fluid::dead_nodes(box, pipe));
    const fluid::WallForcing ws = fluid::make_wall_forcing(box, all, 6);
    held += ws.stencil.points;
    shared_held += ws.shared_local.size();
    shared_count = ws.shared_count;
    for (std::size_t j = 1; j < ws.shared_slot.size(); ++j)
      EXPECT_LT(ws.shared_slot[j - 1], ws.shared_slot[j]);
  }
  EXPECT_GT(shared_count, 0u);
  EXPECT_EQ(shared_held, 2 * shared_count);  // each shared point on both slabs
  EXPECT_EQ(held, w.stencil.points + shared_count);
  EXPECT_THROW(fluid::make_wall_forcing(fluid::Box(lattice::split_x(24, 2, 0), 16, 16,
                                                   fluid::Face::wall, fluid::Face::wall),
                                        all, 6, true),
               std::invalid_argument);
}
