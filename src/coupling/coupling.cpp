#include "coupling/coupling.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>

#include "fluid/walls.hpp"
#include "membrane/shape.hpp"

namespace coupling {

Cell make_cell(membrane::Mesh mesh, std::vector<Vec3> x0, const membrane::Moduli& moduli) {
  Cell c;
  c.elasticity = membrane::make_elasticity(mesh, x0, moduli);
  c.force.assign(x0.size(), Vec3{});
  c.velocity.assign(x0.size(), Vec3{});
  c.mesh = std::move(mesh);
  c.x = std::move(x0);
  return c;
}

namespace {

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t) {
  return std::chrono::duration<double>(clock_type::now() - t).count();
}

// The vertices of all cells as three coordinate arrays, cell after cell.
void gather(const Membranes& m, std::vector<double> (&xyz)[3]) {
  for (auto& v : xyz)
    v.clear();
  for (const Cell& c : m.cells)
    for (const Vec3& p : c.x) {
      xyz[0].push_back(p.x);
      xyz[1].push_back(p.y);
      xyz[2].push_back(p.z);
    }
}

int wrap(int j, int n) {
  return ((j % n) + n) % n;
}

// a() and b() side by side, one thread each (in turn on one thread). An error in either is
// thrown again after both, a's first.
template <class A, class B>
void side_by_side(A&& a, B&& b) {
  std::exception_ptr error[2];
#pragma omp parallel sections
  {
#pragma omp section
    try {
      a();
    } catch (...) {
      error[0] = std::current_exception();
    }
#pragma omp section
    try {
      b();
    } catch (...) {
      error[1] = std::current_exception();
    }
  }
  for (const std::exception_ptr& e : error)
    if (e) std::rethrow_exception(e);
}

// m.stencil and m.flagged from the vertices at xyz. The two are each a sort, independent: one
// thread each (a vertex beyond a wall face makes build_stencil throw).
void build_stencil_and_flags(Membranes& m, const fluid::Box& box,
                             const std::vector<double> (&xyz)[3]) {
  ++m.stencil_builds;
  side_by_side(
      [&] {
        ibm::build_stencil(fluid::ibm_grid(box), xyz[0], xyz[1], xyz[2], ibm::Kernel::trilinear,
                           m.stencil);
      },
      [&] { flagged_nodes(m, box, m.flagged); });
}

}  // namespace

void spread_membrane_forces(Membranes& m, fluid::Fluid& fluid) {
  const fluid::Box& box = fluid.box;
  std::vector<double>(&xyz)[3] = m.work_x;
  std::vector<double>(&f)[3] = m.work_f;
  Membranes::Times& times = m.last_times;
  const auto t0 = clock_type::now();
  gather(m, xyz);
  const double gathered = seconds_since(t0);
  // The forces (Eq. 3) and the stencil's weights side by side (19 and 16 us a step of the paper's
  // cell, one after the other). Where every vertex reaches the nodes it reached at the last
  // step, with a nonzero weight on each (it has stayed in its lattice cell), only the weights
  // change: the flagged nodes are those cells' corners still, and the stencil needs no sort (the
  // two sorts took about 90 us a step of the paper's cell on 2 threads: docs/performance.md,
  // part 5 (15)); else it is built after.
  bool updated = false;
  side_by_side(
      [&] {
        const auto t = clock_type::now();
        for (std::vector<double>& v : f)
          v.clear();
        for (Cell& c : m.cells) {
          membrane::compute_forces(c.mesh, c.elasticity, c.x, c.force);  // Eq. 3
          for (const Vec3& F : c.force) {
            f[0].push_back(F.x);
            f[1].push_back(F.y);
            f[2].push_back(F.z);
          }
        }
        times.forces = seconds_since(t);
      },
      [&] {
        const auto t = clock_type::now();
        updated = ibm::update_stencil_weights(fluid::ibm_grid(box), xyz[0], xyz[1], xyz[2],
                                              ibm::Kernel::trilinear, m.stencil);
        times.stencil = gathered + seconds_since(t);
      });
  if (!updated) {
    const auto t = clock_type::now();
    build_stencil_and_flags(m, box, xyz);
    times.stencil += seconds_since(t);
  }
  const auto t1 = clock_type::now();
  fluid::NodeForces& out = fluid.membrane;
  out.flagged = m.flagged;
  out.nodes = m.stencil.nodes;
  out.fx.resize(out.nodes.size());
  out.fy.resize(out.nodes.size());
  out.fz.resize(out.nodes.size());
  ibm::spread(m.stencil, {{f[0].data(), f[1].data(), f[2].data()}},
              {{out.fx.data(), out.fy.data(), out.fz.data()}});
  out.viscosity = m.viscosity;
  times.spread = seconds_since(t1);
}

void flagged_nodes(const Membranes& m, const fluid::Box& box, std::vector<std::size_t>& flagged) {
  // Every corner of a lattice cell that holds a vertex, also where a weight is zero. Beyond a
  // wall face there is no node to flag; periodic faces wrap.
  flagged.clear();
  const auto axis = [](int j, const fluid::Axis& a) {
    return a.face == fluid::Face::periodic ? wrap(j, a.n) : (j >= 0 && j < a.n ? j : -1);
  };
  for (const Cell& c : m.cells)
    for (const Vec3& v : c.x) {
      const int x0 = int(std::floor(v.x)), y0 = int(std::floor(v.y)), z0 = int(std::floor(v.z));
      for (int dz = 0; dz < 2; ++dz)
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int x = box.owned_x(x0 + dx), y = axis(y0 + dy, box.y), z = axis(z0 + dz, box.z);
            if (x >= 0 && y >= 0 && z >= 0) flagged.push_back(box.index(x, y, z));
          }
    }
  std::sort(flagged.begin(), flagged.end());
  flagged.erase(std::unique(flagged.begin(), flagged.end()), flagged.end());
}

namespace {

// The sums of this slab's share over the ranks.
void sum_over_ranks(Membranes& m, std::vector<double> (&v)[3]) {
  if (!m.exchange) return;
  for (std::vector<double>& c : v)
    m.exchange->sum(c);
}

void set_velocities(Membranes& m) {
  std::size_t k = 0;
  for (Cell& c : m.cells)
    for (Vec3& v : c.velocity) {
      v = {m.work_u[0][k], m.work_u[1][k], m.work_u[2][k]};
      ++k;
    }
}

}  // namespace

void interpolate_velocity(Membranes& m, const fluid::Fields& f) {
  const auto t = clock_type::now();
  std::vector<double>(&u)[3] = m.work_u;
  for (auto& c : u)
    c.resize(m.stencil.points);
  ibm::interpolate(m.stencil, {{f.ux.data(), f.uy.data(), f.uz.data()}},
                   {{u[0].data(), u[1].data(), u[2].data()}});
  sum_over_ranks(m, u);
  set_velocities(m);
  m.last_times.interpolation = seconds_since(t);
}

void interpolate_velocity(Membranes& m, const fluid::Fields& f, const fluid::Derived& d,
                          const std::array<double, 3>& body_force, double alpha) {
  if (alpha == 0.0) return interpolate_velocity(m, f);
  const auto t = clock_type::now();
  std::vector<double>(&u)[3] = m.work_u;
  std::vector<double>(&v)[3] = m.work_v;  // sum of (V + F) W
  for (auto& c : u)
    c.resize(m.stencil.points);
  for (auto& c : v)
    c.resize(m.stencil.points);
  ibm::interpolate(m.stencil, {{f.ux.data(), f.uy.data(), f.uz.data()}},
                   {{u[0].data(), u[1].data(), u[2].data()}});
  ibm::interpolate(m.stencil, {{d.vx.data(), d.vy.data(), d.vz.data()}},
                   {{v[0].data(), v[1].data(), v[2].data()}});
  sum_over_ranks(m, u);
  sum_over_ranks(m, v);
  for (std::size_t k = 0; k < m.stencil.points; ++k)  // the weights sum to 1: + body force
    for (int a = 0; a < 3; ++a)
      u[a][k] += alpha * (body_force[std::size_t(a)] + v[a][k]);
  set_velocities(m);
  m.last_times.interpolation = seconds_since(t);
}

double conserve_volume(Membranes& m) {
  double largest = 0;
  for (Cell& c : m.cells) {
    const std::size_t n = c.x.size();
    std::vector<Vec3>& moved = m.work_moved;
    std::vector<Vec3>& g = m.work_gradient;
    std::vector<Vec3>& change = m.work_change;  // sum of -lambda dV/dX over the Newton steps
    moved.resize(n);
    g.resize(n);
    change.assign(n, Vec3{});
    for (std::size_t j = 0; j < n; ++j)
      moved[j] = c.x[j] + c.velocity[j];
    const double v0 = c.elasticity.volume0;
    for (int newton = 0; newton < 4; ++newton) {
      const double residual = membrane::volume(c.mesh, moved) - v0;
      if (std::abs(residual) <= 1e-13 * v0) break;
      membrane::volume_gradient(c.mesh, moved, g);
      double gg = 0;
      for (const Vec3& gj : g)
        gg += dot(gj, gj);
      const double lambda = residual / gg;
      for (std::size_t j = 0; j < n; ++j) {
        moved[j] -= lambda * g[j];
        change[j] -= lambda * g[j];
      }
    }
    for (std::size_t j = 0; j < n; ++j) {
      c.velocity[j] += change[j];
      largest = std::max(largest, norm(change[j]));
    }
  }
  return largest;
}

void move_vertices(Membranes& m) {
  const auto t = clock_type::now();
  for (Cell& c : m.cells)
    for (std::size_t j = 0; j < c.x.size(); ++j)
      c.x[j] += c.velocity[j];  // Eq. 25
  m.last_times.move = seconds_since(t);
}

CellWork cell_work(const Membranes& m) {
  const ibm::Stencil& s = m.stencil;
  const double v = double(s.points), e = double(s.point_node.size()), n = double(s.nodes.size());
  CellWork w;
  for (const Cell& c : m.cells)
    w.forces += membrane::force_work(c.mesh, c.elasticity);
  w.forces.loads += 3 * v;  // the forces copied into work_f
  // The positions gathered (3 loads a vertex), then update_stencil_weights (a trilinear kernel):
  // per vertex its position (3), point_begin (1), 2 weights an axis (15 flops: the floor, and
  // a difference and 1 - |r| a weight) and their products at its 8 nodes (16); per entry its
  // node and whether it is dead, and then its node-ordered copy (node_entry, point_weight).
  w.stencil = {31 * v, 7 * v + 4 * e};
  // ibm::spread: per entry its point, weight and 3 forces, 3 FMAs; per node its range (2) and
  // the two partial sums' adds (3); the nodes and the flagged nodes copied into NodeForces.
  w.spread = {6 * e + 3 * n, 5 * e + 3 * n + double(m.flagged.size())};
  // ibm::interpolate of u (and, for alpha != 0, of V + F): per entry its node, weight and 3
  // values, 3 FMAs, and its node again for the prefetch 8 vertices ahead (the prefetches
  // themselves not counted); per vertex its range and the range 8 ahead (4). Then, for alpha != 0,
  // u + alpha (body force + V) (9 flops, 6 loads); the vertices' velocities set (3 loads).
  const double interpolations = m.velocity_alpha == 0.0 ? 1 : 2;
  w.interpolation = {interpolations * 6 * e, interpolations * (6 * e + 4 * v) + 3 * v};
  if (m.velocity_alpha != 0.0) w.interpolation += {9 * v, 6 * v};
  w.move = {3 * v, 6 * v};  // Eq. 25: X and U_j, 3 adds
  return w;
}

namespace {

// Twice the signed area of (a, b, p) in the (y, z) plane.
double edge(const Vec3& a, const Vec3& b, double y, double z) {
  return (b.y - a.y) * (z - a.z) - (b.z - a.z) * (y - a.y);
}

// Adds `weight` times the length of [x0, x1] inside each node's [i - 1/2, i + 1/2] to frac.
void cover(double x0, double x1, double weight, const fluid::Box& box, int y, int z,
           std::vector<double>& frac) {
  for (int i = int(std::floor(x0 + 0.5)); i <= int(std::floor(x1 + 0.5)); ++i) {
    const double len = std::min(x1, i + 0.5) - std::max(x0, i - 0.5);
    const int x = box.owned_x(i);
    if (len > 0 && x >= 0) frac[box.index(x, y, z)] += weight * len;
  }
}

}  // namespace

void initialise_phase(const Membranes& m, fluid::Fluid& fluid) {
  const fluid::Box& box = fluid.box;
  std::vector<double> frac(box.size(), 0.0);
  // Sub-lines a quarter away from the node, nudged off the mesh's symmetry planes.
  const double offsets[2] = {-0.25 + 1.234567e-7, 0.25 + 2.345678e-7};
  for (const Cell& c : m.cells) {
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    for (const Vec3& p : c.x) {
      lo[0] = std::min(lo[0], p.y);
      hi[0] = std::max(hi[0], p.y);
      lo[1] = std::min(lo[1], p.z);
      hi[1] = std::max(hi[1], p.z);
    }
    // The rows of nodes that the cell can reach (unwrapped; wrapped below on periodic faces).
    const auto range = [](double l, double h, const fluid::Axis& a) {
      const int j0 = int(std::floor(l)), j1 = int(std::floor(h)) + 1;
      if (a.face == fluid::Face::periodic) return std::pair{j0, j1};
      return std::pair{std::max(0, j0), std::min(a.n - 1, j1)};
    };
    const auto [y0, y1] = range(lo[0], hi[0], box.y);
    const auto [z0, z1] = range(lo[1], hi[1], box.z);
    std::vector<double> cross;
    for (int z = z0; z <= z1; ++z)
      for (int y = y0; y <= y1; ++y)
        for (double oz : offsets)
          for (double oy : offsets) {
            const double ly = y + oy, lz = z + oz;
            cross.clear();
            for (const membrane::Triangle& t : c.mesh.triangles) {
              const Vec3 &a = c.x[t[0]], &b = c.x[t[1]], &d = c.x[t[2]];
              const double wa = edge(b, d, ly, lz), wb = edge(d, a, ly, lz),
                           wd = edge(a, b, ly, lz);
              if ((wa > 0 && wb > 0 && wd > 0) || (wa < 0 && wb < 0 && wd < 0)) {
                cross.push_back((wa * a.x + wb * b.x + wd * d.x) / (wa + wb + wd));
              }
            }
            if (cross.size() % 2 != 0) continue;  // a degenerate line: leave it out
            std::sort(cross.begin(), cross.end());
            for (std::size_t k = 0; k < cross.size(); k += 2)
              cover(cross[k], cross[k + 1], 0.25, box, wrap(y, box.ny), wrap(z, box.nz), frac);
          }
  }
  const fluid::Coexistence co = fluid.params.coexistence;
  for (std::size_t n = 0; n < box.size(); ++n) {
    if (frac[n] > 0)
      fluid.now.phi[n] = co.phi_min + std::min(frac[n], 1.0) * (co.phi_max - co.phi_min);
  }
}

CellState measure(const Cell& cell) {
  CellState s{};
  s.centroid = membrane::centroid(cell.x);
  Vec3 lo = cell.x[0], hi = cell.x[0];
  for (const Vec3& p : cell.x) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  s.extent = hi - lo;
  s.gamma = 2 * s.extent.x / (s.extent.y + s.extent.z);
  for (const Vec3& v : cell.velocity)
    s.velocity += v;
  s.velocity = s.velocity / double(cell.velocity.size());
  s.area = membrane::area(cell.mesh, cell.x) / cell.elasticity.area0;
  s.volume = membrane::volume(cell.mesh, cell.x) / cell.elasticity.volume0;
  return s;
}

}  // namespace coupling
