// The wall's multi-direct forcing in point space (fluid::apply_wall_forcing) against the
// iterations of Eqs. 20-24 done on the lattice, as the paper writes them.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "../precision/tolerance.hpp"
#include "fluid/walls.hpp"
#include "geometry/pipe.hpp"

namespace {

// Point space against the lattice's iterations, relative: 1e-13 in double; in single the
// lattice's u* + G is rounded to float at each iteration, 6e-8 of u (measured: up to 5.8e-8).
constexpr double kPointSpace = rbcflow_test::tolerance(1e-13, 5e-7);

// Eqs. 20-24 literally: spread G onto the nodes, u = u* + G, interpolate, G -= U; L times.
void forcing_on_the_lattice(fluid::WallForcing& w, fluid::Fields& f) {
  const std::size_t np = w.stencil.points, nn = w.stencil.nodes.size();
  std::vector<double> ustar[3], g[3], gn[3], u[3];
  fluid::real* field[3] = {f.ux.data(), f.uy.data(), f.uz.data()};
  for (int a = 0; a < 3; ++a) {
    g[a].resize(np);
    u[a].resize(np);
    gn[a].resize(nn);
    for (std::size_t m = 0; m < nn; ++m)
      ustar[a].push_back(field[a][w.stencil.nodes[m]]);
  }
  auto interpolate = [&] {
    ibm::interpolate(w.stencil, {{field[0], field[1], field[2]}}, {{u[0].data(), u[1].data(), u[2].data()}});
  };
  auto correct = [&] {
    ibm::spread(w.stencil, {{g[0].data(), g[1].data(), g[2].data()}},
                {{gn[0].data(), gn[1].data(), gn[2].data()}});
    for (int a = 0; a < 3; ++a)
      for (std::size_t m = 0; m < nn; ++m)
        field[a][w.stencil.nodes[m]] = ustar[a][m] + gn[a][m];
  };
  interpolate();
  for (int a = 0; a < 3; ++a)
    for (std::size_t k = 0; k < np; ++k)
      g[a][k] = -u[a][k];
  for (int l = 0; l < w.iterations; ++l) {
    correct();
    interpolate();
    for (int a = 0; a < 3; ++a)
      for (std::size_t k = 0; k < np; ++k)
        g[a][k] -= u[a][k];
  }
  correct();
}

// Random u* on the live nodes; apply_wall_forcing against the iterations on the lattice: the
// largest difference over the largest |u_x| (which must not be tiny). Times the call too.
double relative_difference(fluid::WallForcing& w, const fluid::Box& box, double* seconds) {
  fluid::Fields f(box.size());
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 1e-3);
  for (fluid::Field* c : {&f.ux, &f.uy, &f.uz})
    for (std::size_t m = 0; m < box.size(); ++m)
      (*c)[m] = box.is_dead(m) ? fluid::real(std::nan("")) : fluid::real(n(rng));  // dead: unread
  fluid::Fields g = f;
  const auto t0 = std::chrono::steady_clock::now();
  fluid::apply_wall_forcing(w, f);
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  forcing_on_the_lattice(w, g);
  double worst = 0, scale = 0;
  for (std::size_t m = 0; m < box.size(); ++m) {
    if (box.is_dead(m)) {
      EXPECT_TRUE(std::isnan(f.ux[m]) && std::isnan(f.uy[m]) && std::isnan(f.uz[m]));
      continue;
    }
    worst = std::max({worst, std::abs(double(f.ux[m]) - g.ux[m]),
                      std::abs(double(f.uy[m]) - g.uy[m]), std::abs(double(f.uz[m]) - g.uz[m])});
    scale = std::max(scale, std::abs(double(g.ux[m])));
  }
  EXPECT_GT(scale, 1e-3);
  return worst / scale;
}

// A constricted circular pipe 12 across in a box of 20 x 18 x 18 nodes, centred between nodes.
struct SmallPipe {
  geometry::Pipe pipe;
  fluid::Box box;
  geometry::WallPoints points;
};
SmallPipe small_constricted_pipe() {
  SmallPipe c;
  c.pipe.size = 12;
  c.pipe.cy = c.pipe.cz = 8.5;
  c.pipe.period = 20;
  c.pipe.constriction = geometry::Constriction{4.0, 5.0, 8.0};
  c.box = fluid::Box(20, 18, 18, fluid::Face::wall, fluid::Face::wall);
  c.box.set_dead(fluid::dead_nodes(c.box, c.pipe));
  c.points = geometry::make_wall_points(c.pipe, 0, 1.0);
  return c;
}

// A straight pipe 11 across in a box of 12 x 18 x 18 nodes, centred between nodes, its rings of
// per_ring points (0: by the spacing, 1).
SmallPipe small_straight_pipe(geometry::PipeShape shape, int per_ring) {
  SmallPipe c;
  c.pipe.shape = shape;
  c.pipe.size = 11;
  c.pipe.cy = c.pipe.cz = 8.5;
  c.pipe.period = 12;
  c.box = fluid::Box(12, 18, 18, fluid::Face::wall, fluid::Face::wall);
  c.box.set_dead(fluid::dead_nodes(c.box, c.pipe));
  c.points = geometry::make_wall_points(c.pipe, per_ring, 1.0);
  return c;
}

// The rows of A: each taken once, in two stages, as a row or in an octet's lane (a half octet's
// 4 beyond not counted); lanes 1 and 5 the rows their place gives. Returns the octets of 8.
std::size_t expect_octets_cover_their_rows_once(const fluid::WallForcing& w) {
  std::vector<int> seen(w.stencil.points, 0);
  for (const fluid::RingRows::Ring& r : w.rings.rings)
    for (std::size_t k = r.first; k < r.first + r.size; ++k)
      ++seen[k];
  for (std::uint32_t k : w.rings.general)
    ++seen[k];
  std::size_t full = 0;
  for (const fluid::OctetRows::Octet& o : w.octets.octets) {
    const int lanes = o.half ? 4 : 8;
    full += o.half ? 0 : 1;
    for (int l = 0; l < lanes; ++l)
      ++seen[fluid::OctetRows::row(o, l)];
    EXPECT_EQ(fluid::OctetRows::row(o, 1), o.first + o.t + o.m);  // a quarter turn on
    if (!o.half) {
      EXPECT_EQ(fluid::OctetRows::row(o, 5), o.first + o.m - o.t);  // mirrored, turned
    }
  }
  for (int count : seen)
    EXPECT_EQ(count, 1);
  return full;
}

// The spread's nodes: each in one node octet's lanes or among the plain nodes, once; lane a + 4 e
// of an octet the image of lane 0 by r^a f^e in its plane (r the quarter turn anticlockwise
// about the centre, twice_centre = 2 cy = 2 cz; f a mirror of the lattice through it). Returns
// the nodes in octets of 8.
std::size_t expect_node_octets_cover_the_nodes_once(const fluid::WallForcing& w,
                                                    const fluid::Box& box, int twice_centre) {
  const fluid::NodeOctets& no = w.node_octets;
  std::vector<int> seen(w.stencil.nodes.size(), 0);
  struct P {
    long x, y, z;  // x, and 2 y and 2 z about the centre
  };
  auto at = [&](std::uint32_t m) {
    const auto [x, y, z] = box.coordinates(w.stencil.nodes[m]);
    return P{long(x), 2 * long(y) - twice_centre, 2 * long(z) - twice_centre};
  };
  auto turned = [](P p, int a) {
    for (int q = 0; q < a; ++q)
      p = P{p.x, -p.z, p.y};
    return p;
  };
  auto same = [](P p, P q) { return p.x == q.x && p.y == q.y && p.z == q.z; };
  std::size_t full = 0;
  for (const fluid::NodeOctets::Octet& o : no.octets) {
    const int lanes = o.half ? 4 : 8;
    full += o.half ? 0 : 8;
    for (int l = 0; l < lanes; ++l)
      ++seen[o.node[l]];
    const P p0 = at(o.node[0]);
    for (int a = 1; a < 4; ++a)
      EXPECT_TRUE(same(at(o.node[a]), turned(p0, a)));
    if (o.half) continue;
    const P p4 = at(o.node[4]);
    EXPECT_TRUE(same(p4, P{p0.x, p0.y, -p0.z}) || same(p4, P{p0.x, -p0.y, p0.z}) ||
                same(p4, P{p0.x, p0.z, p0.y}) || same(p4, P{p0.x, -p0.z, -p0.y}));
    for (int a = 1; a < 4; ++a)
      EXPECT_TRUE(same(at(o.node[4 + a]), turned(p4, a)));
  }
  for (std::uint32_t m : no.plain)
    ++seen[m];
  // Or in a stretch (NodeStretches): consecutive nodes along x.
  std::vector<unsigned char> stretched(seen.size(), 0);
  for (const fluid::NodeStretches::Stretch& t : w.stretches.stretches) {
    EXPECT_GE(t.count, 1u);
    EXPECT_LT(t.term_begin, t.term_end);
    for (std::uint32_t i = 0; i < t.count; ++i) {
      EXPECT_EQ(w.stencil.nodes[t.m + i], t.n + i);
      ++seen[t.m + i];
      stretched[t.m + i] = 1;
    }
  }
  for (int count : seen)
    EXPECT_EQ(count, 1);
  // The runs that u = u* + G goes over: every node not in a stretch once, in order, each run's
  // nodes consecutive indices, at most kRun of them.
  std::size_t next = 0;
  for (const fluid::NodeOctets::Run& r : no.runs) {
    while (next < stretched.size() && stretched[next])
      ++next;
    EXPECT_EQ(r.m, next);
    EXPECT_GE(r.count, 1u);
    EXPECT_LE(r.count, fluid::NodeOctets::kRun);
    for (std::uint32_t i = 0; i < r.count; ++i) {
      EXPECT_EQ(w.stencil.nodes[r.m + i], r.n + i);
      EXPECT_FALSE(stretched[r.m + i]);
    }
    next = r.m + r.count;
  }
  while (next < stretched.size() && stretched[next])
    ++next;
  EXPECT_EQ(next, w.stencil.nodes.size());
  return full;
}

}  // namespace

TEST(WallForcing, PointSpaceIterationsEqualTheLatticeOnes) {
  const SmallPipe c = small_constricted_pipe();
  const fluid::Box& box = c.box;
  fluid::WallForcing w = fluid::make_wall_forcing(box, c.points, 6);
  EXPECT_GT(w.a.entries, 20 * w.stencil.points);  // each point overlaps many others
  // The straight stretch's rings in two stages (RingRows), the constriction's rows from A, 8 at
  // a time by the section's quarter turns and mirror (OctetRows: the pipe centred between
  // nodes), 4 at a time where a point is its own mirror image or its quarter turn's.
  EXPECT_GT(w.rings.rows(), 0u);
  EXPECT_GT(w.octets.rows(), w.stencil.points / 2);
  const std::size_t full = expect_octets_cover_their_rows_once(w);
  EXPECT_GT(full, w.octets.octets.size() / 2);
  EXPECT_LT(full, w.octets.octets.size());
  // The spread too: its nodes' images (those on the mirror lines 4 at a time).
  // The straight stretch's nodes in stretches along x, the others (the constriction's) in octets.
  const std::size_t full_nodes = expect_node_octets_cover_the_nodes_once(w, box, 17);
  EXPECT_GT(w.stretches.nodes(), w.stencil.nodes.size() / 20);  // 224 of 3488: a short stretch
  EXPECT_GT(full_nodes, (w.stencil.nodes.size() - w.stretches.nodes()) * 3 / 4);
  EXPECT_LT(full_nodes, w.node_octets.nodes());
  EXPECT_EQ(w.rings.rows() + w.octets.rows() + w.rings.general.size(), w.stencil.points);
  double seconds = 0;
  const double difference = relative_difference(w, box, &seconds);
  EXPECT_LT(difference, kPointSpace);
  // Its three parts timed (rbcflow bench reports them), within the whole call.
  const fluid::WallForcing::Times& t = w.last_times;
  EXPECT_GT(t.interpolation, 0.0);
  EXPECT_GT(t.iterations, 0.0);
  EXPECT_GT(t.correction, 0.0);
  EXPECT_LE(t.interpolation + t.iterations + t.correction, seconds);
  std::printf("point-space forcing against the lattice iterations: largest |du| / |u| %.3g\n",
              difference);
}

// Stage 1's arrays as band_product reads and writes them in vectors of 8 from a cache line:
// the diagonals and H from a line, each ring's at a multiple of 8, a diagonal's weights beyond
// the ring's points 0; each term pointing at its ring's H.
void expect_bands_on_cache_lines(const fluid::RingRows& r) {
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(r.diagonal.data()) % 64, 0u);
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(r.h[c].data()) % 64, 0u);
  std::vector<std::size_t> h_at;
  for (const fluid::RingRows::Band& b : r.bands) {
    EXPECT_EQ(b.pitch() % 8, 0u);
    EXPECT_GE(b.pitch(), b.size);
    EXPECT_LT(b.pitch(), b.size + 8);
    EXPECT_EQ(b.values % 8, 0u);
    EXPECT_EQ(b.h_at % 8, 0u);
    h_at.push_back(b.h_at);
    for (std::size_t d = 0; d < 2 * std::size_t(b.band) + 1; ++d)
      for (std::size_t s = b.size; s < b.pitch(); ++s)
        EXPECT_EQ(r.diagonal[b.values + d * b.pitch() + s], 0.0);
  }
  for (const fluid::RingRows::Term& t : r.terms)
    EXPECT_NE(std::find(h_at.begin(), h_at.end(), t.first), h_at.end());
}

// A straight pipe: every ring in two stages (stage 1 by diagonals of the in-ring block, stage 2
// over the near rings), for a circular and a square section, and the same forcing as on the
// lattice. The ratios r(i, i') follow from the 1-D kernel, w = 1/4, 1/2, 1/4 at integer x: r = 1
// at the ring itself, (1/4) / (3/8) = 2/3 at 1 apart, (1/16) / (3/8) = 1/6 at 2 apart, and 0 (no
// term) beyond.
// With the flux correction the spread force stays at the nodes (g_nodes, for div G): there it is
// u - u*, whether a stretch spread it or the octets and plain rows did.
TEST(WallForcing, FluxCorrectionKeepsTheSpreadForceAtEachNode) {
  const SmallPipe c = small_constricted_pipe();
  fluid::WallForcing w = fluid::make_wall_forcing(c.box, c.points, 6, true);
  ASSERT_GT(w.stretches.nodes(), 0u);
  ASSERT_LT(w.stretches.nodes(), w.stencil.nodes.size());
  fluid::Fields f(c.box.size());
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 1e-3);
  for (fluid::Field* u : {&f.ux, &f.uy, &f.uz})
    for (std::size_t m = 0; m < c.box.size(); ++m)
      (*u)[m] = c.box.is_dead(m) ? 0.0 : fluid::real(n(rng));
  const fluid::Fields before = f;
  fluid::apply_wall_forcing(w, f);
  const fluid::Field* after[3] = {&f.ux, &f.uy, &f.uz};
  const fluid::Field* start[3] = {&before.ux, &before.uy, &before.uz};
  double worst = 0, largest = 0;
  for (std::size_t m = 0; m < w.stencil.nodes.size(); ++m)
    for (int a = 0; a < 3; ++a) {
      const std::size_t node = w.stencil.nodes[m];
      const double du = double((*after[a])[node]) - double((*start[a])[node]);
      worst = std::max(worst, std::abs(w.g_nodes[a][m] - du));
      largest = std::max(largest, std::abs(du));
    }
  EXPECT_GT(largest, 1e-4);
  // u* + G rounded: half an ulp of u's 1e-3 (of float's up to 8e-3 in single: 1.2e-10 measured)
  EXPECT_LT(worst, rbcflow_test::tolerance(1e-17, 5e-10));
}

TEST(WallForcing, StraightPipesRingsTakeTwoStagesAndGiveTheLatticeIterations) {
  for (geometry::PipeShape shape : {geometry::PipeShape::circular, geometry::PipeShape::square}) {
    const SmallPipe c = small_straight_pipe(shape, 0);
    const fluid::Box& box = c.box;
    fluid::WallForcing w = fluid::make_wall_forcing(box, c.points, 6);
    const fluid::RingRows& r = w.rings;
    EXPECT_EQ(r.rows(), w.stencil.points);
    EXPECT_TRUE(r.general.empty());
    ASSERT_EQ(r.rings.size(), 12u);
    ASSERT_EQ(r.terms.size(), 5u * 12u);
    const double expected[5] = {1.0 / 6.0, 2.0 / 3.0, 1.0, 2.0 / 3.0, 1.0 / 6.0};
    for (std::size_t t = 0; t < 5; ++t)
      EXPECT_NEAR(r.terms[t].ratio, expected[t], 1e-15);
    EXPECT_EQ(r.diagonal.size(), (2 * std::size_t(r.bands[0].band) + 1) * r.bands[0].pitch());
    expect_bands_on_cache_lines(r);
    // The rings at x = 1 .. 9 in runs (those at 0, 10 and 11 reach across the periodic x
    // boundary); the nodes at x = 2 .. 8, which only they reach, in stretches of 7 along x.
    EXPECT_EQ(w.separable.run_index.size(), w.stencil.points * 9 / 12);
    ASSERT_GT(w.stretches.stretches.size(), 0u);
    for (const fluid::NodeStretches::Stretch& t : w.stretches.stretches)
      EXPECT_EQ(t.count, 7u);
    double seconds = 0;
    EXPECT_LT(relative_difference(w, box, &seconds), kPointSpace);
  }
}

// Stage 1 for every band: rings of 24 points (band 3 or so) and of 80 on a ring 11 across (0.43
// apart: band 9 and more, beyond band_block's shuffles of three vectors), each the lattice's
// forcing.
TEST(WallForcing, StageOneGivesTheLatticeIterationsForEveryBand) {
  int narrowest = 100, widest = 0;
  for (int per_ring : {24, 80}) {
    SmallPipe c = small_straight_pipe(geometry::PipeShape::circular, per_ring);
    fluid::WallForcing w = fluid::make_wall_forcing(c.box, c.points, 6);
    EXPECT_EQ(w.rings.rows(), w.stencil.points);
    expect_bands_on_cache_lines(w.rings);
    for (const fluid::RingRows::Band& b : w.rings.bands) {
      narrowest = std::min(narrowest, int(b.band));
      widest = std::max(widest, int(b.band));
    }
    double seconds = 0;
    EXPECT_LT(relative_difference(w, c.box, &seconds), kPointSpace) << per_ring << " a ring";
  }
  EXPECT_LE(narrowest, 8);  // band_block's shuffles
  EXPECT_GT(widest, 8);     // its loads at s + d
}

// A constriction a thousand times too shallow to change the rings' point counts: its rings
// differ from the straight ones by 1e-7 of a lattice unit, so their rows match r A_{k'j} to about
// 1e-8 only. They must not take two stages (the build's check of 1e-14 of a row's largest entry),
// or the forcing would be off by that much; they stay rows of A, or are taken by quarter turns.
TEST(WallForcing, RingsThatDifferSlightlyStayRowsOfA) {
  geometry::Pipe pipe;
  pipe.size = 11;
  pipe.cy = pipe.cz = 8.5;
  pipe.period = 16;
  pipe.constriction = geometry::Constriction{2.0, 3.0, 11.0 - 2e-7};
  fluid::Box box(16, 18, 18, fluid::Face::wall, fluid::Face::wall);
  box.set_dead(fluid::dead_nodes(box, pipe));
  const geometry::WallPoints points = geometry::make_wall_points(pipe, 0, 1.0);
  fluid::WallForcing w = fluid::make_wall_forcing(box, points, 6);
  ASSERT_EQ(points.rings, 16);
  EXPECT_GT(w.rings.rows(), 0u);
  EXPECT_GT(w.rings.general.size() + w.octets.rows(), w.stencil.points / 3);
  double seconds = 0;
  EXPECT_LT(relative_difference(w, box, &seconds), kPointSpace);
}

// Rings turned by 0.1 rad each keep the section's quarter turns (point s to s + n/4) but not its
// mirror (s to -s): the constriction's rows are taken in half octets, 4 rows by the turns alone,
// and give the forcing of the lattice iterations.
TEST(WallForcing, RingsWithoutTheMirrorTakeTheirRowsFourAtATime) {
  SmallPipe p = small_constricted_pipe();
  const fluid::Box& box = p.box;
  geometry::WallPoints& points = p.points;
  const double c = std::cos(0.1), s = std::sin(0.1);
  for (std::size_t k = 0; k < points.x.size(); ++k) {
    const double y = points.y[k] - p.pipe.cy, z = points.z[k] - p.pipe.cz;
    points.y[k] = p.pipe.cy + c * y - s * z;
    points.z[k] = p.pipe.cz + s * y + c * z;
  }
  fluid::WallForcing w = fluid::make_wall_forcing(box, points, 6);
  EXPECT_GT(w.octets.rows(), w.stencil.points / 2);
  EXPECT_EQ(expect_octets_cover_their_rows_once(w), 0u);  // no octet of 8
  EXPECT_EQ(w.rings.rows() + w.octets.rows() + w.rings.general.size(), w.stencil.points);
  EXPECT_EQ(expect_node_octets_cover_the_nodes_once(w, box, 17), 0u);  // the spread's nodes too
  EXPECT_GT(w.node_octets.nodes(), (w.stencil.nodes.size() - w.stretches.nodes()) / 2);
  double seconds = 0;
  EXPECT_LT(relative_difference(w, box, &seconds), kPointSpace);
}

// The constriction's rows 8 or 4 at a time need A unchanged by the section's quarter turn. A
// square constricted pipe centred between nodes has it and the mirror (its perimeter's points
// turn and mirror into one another too); off the centre (by 0.2, or by 1e-9 in z: the check's
// tolerance is 1e-13 of a row's largest entry), or with rings of 30 points (not a multiple of
// 4), the rows stay rows of A. Each gives the forcing of the lattice iterations.
TEST(WallForcing, SectionsSymmetriesTakeTheConstrictionsRowsEightAtATimeWhereTheLatticeHasThem) {
  struct Case {
    geometry::PipeShape shape;
    double cy, cz;
    int points_per_ring;
    bool quads;
  };
  for (const Case c : {Case{geometry::PipeShape::square, 8.5, 8.5, 0, true},
                       Case{geometry::PipeShape::circular, 8.3, 8.3, 0, false},
                       Case{geometry::PipeShape::circular, 8.5, 8.5 + 1e-9, 0, false},
                       Case{geometry::PipeShape::circular, 8.5, 8.5, 30, false}}) {
    geometry::Pipe pipe;
    pipe.shape = c.shape;
    pipe.size = 11;
    pipe.cy = c.cy;
    pipe.cz = c.cz;
    pipe.period = 16;
    pipe.constriction = geometry::Constriction{3.0, 4.0, 7.0};
    fluid::Box box(16, 18, 18, fluid::Face::wall, fluid::Face::wall);
    box.set_dead(fluid::dead_nodes(box, pipe));
    const geometry::WallPoints points = geometry::make_wall_points(pipe, c.points_per_ring, 1.0);
    fluid::WallForcing w = fluid::make_wall_forcing(box, points, 6);
    EXPECT_EQ(w.octets.rows() > 0, c.quads) << c.cy << " " << c.cz;
    if (c.quads) {
      EXPECT_GT(expect_octets_cover_their_rows_once(w), 0u);
    }
    // The spread's nodes by the same symmetries, or (off the centre by 0.2) every one plain.
    const std::size_t full_nodes = expect_node_octets_cover_the_nodes_once(w, box, 17);
    if (c.cy == 8.3) {
      EXPECT_EQ(w.node_octets.nodes(), 0u);
    }
    if (c.quads) {
      EXPECT_GT(full_nodes, w.stencil.nodes.size() / 2);
    }
    EXPECT_EQ(w.rings.rows() + w.octets.rows() + w.rings.general.size(), w.stencil.points);
    EXPECT_GT(c.quads ? w.octets.rows() : w.rings.general.size(), w.stencil.points / 3);
    double seconds = 0;
    EXPECT_LT(relative_difference(w, box, &seconds), kPointSpace) << c.cy << " " << c.cz;
  }
}

// A chunk covers the 4 columns from its first (offsets from the row, cyclic): the ones absent
// inside it hold 0. Rows the same up to a shift, across the periodic end too, are held once.
TEST(WallForcing, ChunkedRowsHoldFourConsecutiveColumnsEachAndRepeatedRowsOnce) {
  fluid::ChunkedRows m;
  const std::size_t n = 40;
  const double value[] = {1, 2, 3, 4, 5, 6, 7, 8};
  const std::uint32_t row0[] = {0, 1, 3, 37, 38, 39};  // offsets 0, 1, 3, -3, -2, -1
  const double value0[] = {4, 5, 6, 1, 2, 3};
  const std::uint32_t row1[] = {0, 1, 2, 4, 38, 39};  // the same offsets and values
  const double value1[] = {3, 4, 5, 6, 1, 2};
  const std::uint32_t row2[] = {3, 4, 5, 6, 7, 9, 12, 13};  // offsets 1 .. 5, 7, 10, 11
  m.add_row(row0, value0, 6, n, 0);
  m.add_row(row1, value1, 6, n, 1);
  m.add_row(row2, value, 8, n, 2);
  m.add_row(row2, value, 0, n, 3);  // an empty row
  const std::uint32_t row4[] = {21, 22, 23, 24, 25, 27, 30, 31};  // row 2's, from base 20
  m.add_row(row4, value, 8, n, 20);
  m.done();
  EXPECT_EQ(m.row_base, (std::vector<std::uint32_t>{0, 1, 2, 3, 20}));
  EXPECT_EQ(m.row_pattern, (std::vector<std::uint32_t>{0, 0, 1, 2, 1}));
  EXPECT_EQ(m.pattern_begin, (std::vector<std::size_t>{0, 2, 5, 5}));
  EXPECT_EQ(m.offset, (std::vector<std::int32_t>{-3, 1, 1, 5, 10}));
  EXPECT_EQ(m.weight, (std::vector<double>{1, 2, 3, 4, 5, 0, 6, 0,  //
                                           1, 2, 3, 4, 5, 0, 6, 0, 7, 8, 0, 0}));
  EXPECT_EQ(m.entries, 28u);
  EXPECT_EQ(m.chunks, 10u);
  EXPECT_EQ(m.reach, 14);  // the chunk at offset 10 reads up to 13
  // The vector it multiplies, extended cyclically on both sides.
  std::vector<double> x(5 + 2 * 3);
  double* v = x.data() + 3;
  for (int k = 0; k < 5; ++k)
    v[k] = 10.0 + k;
  double* const three[3] = {v, v, v};
  fluid::extend_cyclic(three, 5, 3);
  EXPECT_EQ(x, (std::vector<double>{12, 13, 14, 10, 11, 12, 13, 14, 10, 11, 12}));
  // Reaching round more than once (a small slab): still modulo n.
  std::vector<double> y(2 + 2 * 3);
  double* w = y.data() + 3;
  w[0] = 10;
  w[1] = 11;
  double* const two[3] = {w, w, w};
  fluid::extend_cyclic(two, 2, 3);
  EXPECT_EQ(y, (std::vector<double>{11, 10, 11, 10, 11, 10, 11, 10}));
}
