#include "membrane/energy.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "membrane/shape.hpp"

namespace membrane {

namespace {

// Which terms a pass evaluates.
struct Selection {
  bool stretch = false, local_area = false, global_area = false, volume = false, bending = false;
};

Selection only(Term t) {
  Selection s;
  s.stretch = t == Term::stretch;
  s.local_area = t == Term::local_area;
  s.global_area = t == Term::global_area;
  s.volume = t == Term::volume;
  s.bending = t == Term::bending;
  return s;
}

Selection with_nonzero_modulus(const Moduli& k) {
  return {k.stretch > 0, k.local_area > 0, k.global_area > 0, k.volume > 0, k.bending > 0};
}

// An edge with its two triangles: (a, b, o0) and (b, a, o1), both counter-clockwise.
struct Hinge {
  int a, b, o0, o1;
};

Hinge hinge(const Mesh& mesh, int m) {
  return {mesh.edges[m][0], mesh.edges[m][1], mesh.edge_opposite[m][0], mesh.edge_opposite[m][1]};
}

// The dihedral angle theta = atan2((nA x nB) . e/|e|, nA . nB) of the outward normals nA, nB of
// the hinge's triangles; with grad, also its exact gradient with respect to X_a, X_b, X_o0, X_o1.
// d theta / dX_o = -|e| n / |n|^2 (n/|n| over the height of o above the edge); the edge's
// vertices share the rest so that the gradient has no net force and no net torque:
// d/dX_a = -(1 - s0) d/dX_o0 - (1 - s1) d/dX_o1, d/dX_b = -s0 d/dX_o0 - s1 d/dX_o1, with s the
// position of o's foot along the edge from a (0 at a, 1 at b).
double dihedral(const Hinge& h, std::span<const Vec3> x, std::array<Vec3, 4>* grad = nullptr) {
  const Vec3 e = x[h.b] - x[h.a];
  const Vec3 na = cross(e, x[h.o0] - x[h.a]);
  const Vec3 nb = cross(-e, x[h.o1] - x[h.b]);
  const double le = norm(e);
  const double theta = std::atan2(dot(cross(na, nb), e) / le, dot(na, nb));
  if (grad) {
    const Vec3 g0 = -(le / dot(na, na)) * na;
    const Vec3 g1 = -(le / dot(nb, nb)) * nb;
    const double s0 = dot(x[h.o0] - x[h.a], e) / (le * le);
    const double s1 = dot(x[h.o1] - x[h.a], e) / (le * le);
    *grad = {-(1 - s0) * g0 - (1 - s1) * g1, -s0 * g0 - s1 * g1, g0, g1};
  }
  return theta;
}

// The energy of the selected terms at x; adds their forces -dE/dX (Eq. 3) to f.
Energy evaluate(const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x, std::span<Vec3> f,
                Selection on) {
  const Moduli& k = el.moduli;
  Energy e;

  // Global terms of Eq. 2: dE/dX = K (A - A0)/A0^2 dA/dX, and the same for V.
  double global_area_coef = 0, volume_coef = 0;
  if (on.global_area) {
    const double strain = (area(mesh, x) - el.area0) / el.area0;
    e.global_area = 0.5 * k.global_area * strain * strain;
    global_area_coef = k.global_area * strain / el.area0;
  }
  if (on.volume) {
    const double strain = (volume(mesh, x) - el.volume0) / el.volume0;
    e.volume = 0.5 * k.volume * strain * strain;
    volume_coef = k.volume * strain / el.volume0;
  }

  // Per triangle (i, j, k) counter-clockwise with unit normal n: dA_e/dX_i = 1/2 n x (X_k - X_j)
  // and dV/dX_i = 1/6 X_j x X_k (model.md section 5), cyclically for j and k. For V the
  // positions are taken relative to the centroid, which leaves V and its gradient unchanged on a
  // closed mesh and keeps the round-off small far from the origin.
  if (on.local_area || on.global_area || on.volume) {
    const Vec3 c = centroid(x);
    const double v6 = volume_coef / 6;  // dE/dV and the 1/6 of dV/dX
    for (int t = 0; t < int(mesh.triangles.size()); ++t) {
      const auto [i, j, l] = mesh.triangles[t];
      const Vec3 n2 = cross(x[j] - x[i], x[l] - x[i]);  // 2 A_e n
      const Vec3 xi = x[i] - c, xj = x[j] - c, xl = x[l] - c;
      const double area_e = 0.5 * norm(n2);
      double area_coef = global_area_coef;  // dE/dA_e
      if (on.local_area) {
        const double strain = (area_e - el.element_area0[t]) / el.element_area0[t];
        e.local_area += 0.5 * k.local_area * strain * strain;
        area_coef += k.local_area * strain / el.element_area0[t];
      }
      const Vec3 half_n = (0.25 / area_e) * n2;  // n / 2
      f[i] -= area_coef * cross(half_n, xl - xj) + v6 * cross(xj, xl);
      f[j] -= area_coef * cross(half_n, xi - xl) + v6 * cross(xl, xi);
      f[l] -= area_coef * cross(half_n, xj - xi) + v6 * cross(xi, xj);
    }
  }

  if (on.stretch || on.bending) {
    for (int m = 0; m < int(mesh.edges.size()); ++m) {
      if (on.stretch) {  // E^l of Eq. 2: dE/dX_b = K (l - l0)/l0^2 (X_b - X_a)/l
        const auto [a, b] = mesh.edges[m];
        const Vec3 d = x[b] - x[a];
        const double l = norm(d), l0 = el.length0[m];
        const double strain = (l - l0) / l0;
        e.stretch += 0.5 * el.spring_modulus[m] * strain * strain;
        const Vec3 fa = (el.spring_modulus[m] * strain / (l0 * l)) * d;
        f[a] += fa;
        f[b] -= fa;
      }
      if (on.bending) {  // E^b = 1/2 k_b (theta - theta0)^2
        const Hinge h = hinge(mesh, m);
        std::array<Vec3, 4> grad;
        const double dtheta = dihedral(h, x, &grad) - el.dihedral0[m];
        e.bending += 0.5 * k.bending * dtheta * dtheta;
        const double coef = k.bending * dtheta;
        f[h.a] -= coef * grad[0];
        f[h.b] -= coef * grad[1];
        f[h.o0] -= coef * grad[2];
        f[h.o1] -= coef * grad[3];
      }
    }
  }
  return e;
}

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

}  // namespace

std::string_view to_string(Term t) {
  switch (t) {
    case Term::stretch:
      return "stretch";
    case Term::local_area:
      return "local_area";
    case Term::global_area:
      return "global_area";
    case Term::volume:
      return "volume";
    case Term::bending:
      return "bending";
  }
  return "?";
}

double Energy::of(Term t) const {
  switch (t) {
    case Term::stretch:
      return stretch;
    case Term::local_area:
      return local_area;
    case Term::global_area:
      return global_area;
    case Term::volume:
      return volume;
    case Term::bending:
      return bending;
  }
  return 0.0;
}

std::vector<double> dihedral_angles(const Mesh& mesh, std::span<const Vec3> x) {
  std::vector<double> theta(mesh.edges.size());
  for (int m = 0; m < int(mesh.edges.size()); ++m)
    theta[m] = dihedral(hinge(mesh, m), x);
  return theta;
}

Elasticity make_elasticity(const Mesh& mesh, std::span<const Vec3> x0, const Moduli& moduli,
                           std::span<const double> spring_moduli) {
  require(int(x0.size()) == mesh.vertex_count(), "membrane: one position per vertex needed");
  const auto valid = [](double v) { return std::isfinite(v) && v >= 0; };
  require(valid(moduli.stretch) && valid(moduli.local_area) && valid(moduli.global_area) &&
              valid(moduli.volume) && valid(moduli.bending),
          "membrane: the moduli must be finite and >= 0");
  Elasticity el;
  el.moduli = moduli;
  if (spring_moduli.empty()) {
    el.spring_modulus.assign(mesh.edges.size(), moduli.stretch);
  } else {
    require(spring_moduli.size() == mesh.edges.size(), "membrane: one spring modulus per edge");
    require(std::all_of(spring_moduli.begin(), spring_moduli.end(),
                        [](double v) { return std::isfinite(v) && v > 0; }),
            "membrane: the spring moduli must be finite and > 0");
    el.spring_modulus.assign(spring_moduli.begin(), spring_moduli.end());
    el.moduli.stretch = std::accumulate(spring_moduli.begin(), spring_moduli.end(), 0.0) /
                        double(spring_moduli.size());
  }
  for (const auto [a, b] : mesh.edges)
    el.length0.push_back(norm(x0[b] - x0[a]));
  for (const auto [i, j, k] : mesh.triangles)
    el.element_area0.push_back(0.5 * norm(cross(x0[j] - x0[i], x0[k] - x0[i])));
  el.dihedral0 = dihedral_angles(mesh, x0);
  el.area0 = area(mesh, x0);
  el.volume0 = volume(mesh, x0);
  const auto positive = [](double v) { return v > 0; };
  require(std::all_of(el.length0.begin(), el.length0.end(), positive) &&
              std::all_of(el.element_area0.begin(), el.element_area0.end(), positive) &&
              el.volume0 > 0,
          "membrane: degenerate reference shape (a zero-length edge, a zero-area triangle or a "
          "non-positive volume)");
  return el;
}

Energy compute_forces(const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x,
                      std::span<Vec3> force) {
  std::fill(force.begin(), force.end(), Vec3{});
  return evaluate(mesh, el, x, force, with_nonzero_modulus(el.moduli));
}

Work force_work(const Mesh& mesh, const Elasticity& el) {
  const Selection on = with_nonzero_modulus(el.moduli);
  const double v = mesh.vertex_count(), t = double(mesh.triangles.size()),
               m = double(mesh.edges.size());
  Work w;
  // A centroid: 3 adds and 3 loads a vertex (and 3 divides).
  const Work centroid{3 * v + 3, 3 * v};
  // area(): per triangle two edges (6), their cross product (9), its norm (6) and the sum (1);
  // 3 indices and 3 positions.
  if (on.global_area) w += {22 * t, 12 * t};
  // volume(): its centroid, then per triangle 3 positions less it (9), a cross and a dot
  // product (14) and the sum (1).
  if (on.volume) {
    w += centroid;
    w += {24 * t, 12 * t};
  }
  if (on.local_area || on.global_area || on.volume) {
    // The triangles' pass: its centroid; per triangle n2 (15), the three positions less the
    // centroid (9), A_e (7), n / 2 (4) and per vertex 33 (two cross products, their factors,
    // their sum and the force's update); 3 indices, 3 positions, 3 forces; with the local area,
    // its strain, energy and factor (9) from A_e0 (1 load).
    w += centroid;
    w += {134 * t, 21 * t};
    if (on.local_area) w += {9 * t, t};
  }
  // Per edge, the spring (27: its vector, length, strain, energy, force and the two updates;
  // loads: 2 indices, 2 positions, l_m0, K_m, 2 forces) and the hinge (149: two normals, the
  // angle, its gradient at 4 vertices and the 4 updates; loads: 4 indices, 4 positions,
  // theta0, 4 forces).
  if (on.stretch) w += {27 * m, 16 * m};
  if (on.bending) w += {149 * m, 29 * m};
  return w;
}

double add_term_forces(Term t, const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x,
                       std::span<Vec3> force) {
  return evaluate(mesh, el, x, force, only(t)).of(t);
}

Energy energy(const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x) {
  std::vector<Vec3> scratch(x.size());
  return compute_forces(mesh, el, x, scratch);
}

double term_energy(Term t, const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x) {
  std::vector<Vec3> scratch(x.size());
  return add_term_forces(t, mesh, el, x, scratch);
}

}  // namespace membrane
