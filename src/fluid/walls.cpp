#include "fluid/walls.hpp"

#include <algorithm>
#include <cmath>

namespace fluid {

std::vector<unsigned char> dead_nodes(const Box& box, const geometry::Pipe& pipe, double margin) {
  std::vector<unsigned char> dead(box.size(), 0);
#pragma omp parallel for collapse(2) schedule(dynamic)
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x)
        dead[box.index(x, y, z)] = geometry::wall_distance(pipe, x, y, z) > margin ? 1 : 0;
  return dead;
}

WallForcing make_wall_forcing(const Box& box, const geometry::WallPoints& points, int iterations) {
  ibm::Grid grid;
  grid.nx = box.nx;
  grid.ny = box.ny;
  grid.nz = box.nz;
  grid.periodic[1] = box.y.face == Face::periodic;
  grid.periodic[2] = box.z.face == Face::periodic;
  grid.dead = box.dead.empty() ? nullptr : box.dead.data();
  WallForcing w;
  w.stencil = ibm::build_stencil(grid, points.x, points.y, points.z, ibm::Kernel::peskin4);
  w.iterations = iterations;
  for (int a = 0; a < 3; ++a) {
    w.u_star[a].resize(w.stencil.nodes.size());
    w.g_nodes[a].resize(w.stencil.nodes.size());
    w.g_points[a].resize(w.stencil.points);
    w.u_points[a].resize(w.stencil.points);
  }
  return w;
}

namespace {

ibm::Vector3 of(std::vector<double> (&v)[3]) {
  return {{v[0].data(), v[1].data(), v[2].data()}};
}
ibm::ConstVector3 of_const(const std::vector<double> (&v)[3]) {
  return {{v[0].data(), v[1].data(), v[2].data()}};
}

// u(x) = u*(x) + G(x) at the reached nodes, G spread from the point forces (Eqs. 21-22).
void correct(WallForcing& w, Fields& f) {
  ibm::spread(w.stencil, of_const(w.g_points), of(w.g_nodes));
  const std::vector<std::size_t>& nodes = w.stencil.nodes;
  double* u[3] = {f.ux.data(), f.uy.data(), f.uz.data()};
#pragma omp parallel for schedule(static)
  for (std::size_t m = 0; m < nodes.size(); ++m)
    for (int a = 0; a < 3; ++a)
      u[a][nodes[m]] = w.u_star[a][m] + w.g_nodes[a][m];
}

ibm::ConstVector3 velocity(const Fields& f) {
  return {{f.ux.data(), f.uy.data(), f.uz.data()}};
}

}  // namespace

void apply_wall_forcing(WallForcing& w, Fields& f) {
  const std::vector<std::size_t>& nodes = w.stencil.nodes;
  const double* u[3] = {f.ux.data(), f.uy.data(), f.uz.data()};
  for (int a = 0; a < 3; ++a)
    for (std::size_t m = 0; m < nodes.size(); ++m)
      w.u_star[a][m] = u[a][nodes[m]];
  ibm::interpolate(w.stencil, velocity(f), of(w.u_points));  // Eq. 17
  for (int a = 0; a < 3; ++a)
    for (std::size_t k = 0; k < w.stencil.points; ++k)
      w.g_points[a][k] = -w.u_points[a][k];  // Eq. 20, wall velocity 0
  for (int l = 0; l < w.iterations; ++l) {
    correct(w, f);                                             // Eqs. 21-22 with G_l
    ibm::interpolate(w.stencil, velocity(f), of(w.u_points));  // Eq. 23
    for (int a = 0; a < 3; ++a)
      for (std::size_t k = 0; k < w.stencil.points; ++k)
        w.g_points[a][k] -= w.u_points[a][k];  // Eq. 24
  }
  correct(w, f);  // u = u* + G_L
}

double wall_slip(WallForcing& w, const Fields& f) {
  ibm::interpolate(w.stencil, velocity(f), of(w.u_points));
  double worst = 0;
  for (std::size_t k = 0; k < w.stencil.points; ++k) {
    worst = std::max(
        worst, std::sqrt(w.u_points[0][k] * w.u_points[0][k] + w.u_points[1][k] * w.u_points[1][k] +
                         w.u_points[2][k] * w.u_points[2][k]));
  }
  return worst;
}

}  // namespace fluid
