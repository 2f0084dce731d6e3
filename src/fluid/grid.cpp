#include "fluid/grid.hpp"

namespace fluid {

Axis::Axis(int n_nodes, Face f)
    : n(n_nodes),
      face(f),
      minus(n_nodes),
      plus(n_nodes),
      minus_sign(n_nodes, 1.0),
      plus_sign(n_nodes, 1.0),
      minus_out(n_nodes, 0),
      plus_out(n_nodes, 0) {
  for (int j = 0; j < n; ++j) {
    minus[j] = j - 1;
    plus[j] = j + 1;
  }
  if (f == Face::periodic) {
    minus[0] = n - 1;
    plus[n - 1] = 0;
  } else {
    // Ghost j = -1 mirrors node 0, ghost j = n mirrors node n-1.
    minus[0] = 0;
    minus_sign[0] = -1.0;
    minus_out[0] = 1;
    plus[n - 1] = n - 1;
    plus_sign[n - 1] = -1.0;
    plus_out[n - 1] = 1;
  }
}

Box::Box(int nx_, int ny_, int nz_, Face fy, Face fz)
    : nx(nx_), ny(ny_), nz(nz_), y(ny_, fy), z(nz_, fz) {}

Derived::Derived(std::size_t n)
    : chem(n),
      gx(n),
      gy(n),
      gz(n),
      sxx(n),
      syy(n),
      szz(n),
      sxy(n),
      sxz(n),
      syz(n),
      mu(n),
      vx(n),
      vy(n),
      vz(n) {}

}  // namespace fluid
