#pragma once
// The elastic energy of the membrane (paper Eqs. 1-2) and its exact forces F_j = -dE/dX_j
// (Eq. 3), with the reference state (subscript 0) taken from the initial shape.
#include <array>
#include <span>
#include <string_view>
#include <vector>

#include "membrane/mesh.hpp"
#include "membrane/vec3.hpp"

namespace membrane {

// The moduli of Eq. 2 in lattice units. The paper (Section 4.1) sets K^a = K^A = K^V = mean K^l
// = 2.28e-5. Bending is beyond the paper (it neglects it, after Evans 1980) and off by default.
struct Moduli {
  double stretch = 2.28e-5;      // K^l: every spring's modulus, or their mean if given per spring
  double local_area = 2.28e-5;   // K^a, per element
  double global_area = 2.28e-5;  // K^A, total area
  double volume = 2.28e-5;       // K^V
  double bending = 0.0;          // k_b of E^b = 1/2 k_b sum over edges (theta - theta0)^2
};

// The terms of the energy: E^l, the two parts of E^A, E^V (Eq. 2) and the bending energy E^b,
// with theta the dihedral angle between the outward normals of an edge's two triangles.
enum class Term { stretch, local_area, global_area, volume, bending };
inline constexpr std::array<Term, 5> all_terms = {Term::stretch, Term::local_area,
                                                  Term::global_area, Term::volume, Term::bending};
std::string_view to_string(Term t);

// The reference state of Eq. 2 (the initial shape) and the moduli, per spring for K^l_m.
struct Elasticity {
  Moduli moduli;
  std::vector<double> spring_modulus;  // K^l_m
  std::vector<double> length0;         // l_m0, per edge
  std::vector<double> element_area0;   // A_e0, per triangle
  std::vector<double> dihedral0;       // theta0, per edge
  double area0 = 0.0;                  // A_0
  double volume0 = 0.0;                // V_0
};

// The reference state of the shape x0. Without spring_moduli every spring gets moduli.stretch;
// with them (one per edge, each > 0) moduli.stretch becomes their mean. Throws
// std::invalid_argument for a size mismatch, a negative modulus or a degenerate shape.
Elasticity make_elasticity(const Mesh& mesh, std::span<const Vec3> x0, const Moduli& moduli,
                           std::span<const double> spring_moduli = {});

struct Energy {
  double stretch = 0.0, local_area = 0.0, global_area = 0.0, volume = 0.0, bending = 0.0;

  double of(Term t) const;
  double total() const { return stretch + local_area + global_area + volume + bending; }
};

// Sets force[j] = -dE/dX_j (Eq. 3) for the whole energy (terms with a zero modulus skipped) and
// returns its parts at x. One pass over the triangles and one over the edges.
Energy compute_forces(const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x,
                      std::span<Vec3> force);
// Adds -dE_t/dX_j of the one term t to force[j]; returns E_t at x.
double add_term_forces(Term t, const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x,
                       std::span<Vec3> force);

// The work of compute_forces for the terms el's moduli switch on, counted from its code (per
// triangle, edge and vertex), for rbcflow bench's bound of the membrane forces: flops are the
// adds, subtractions, multiplies, divides, square roots and negations as written (an FMA 2, a
// cross product 9, a dot 5, a norm 6, atan2 1), loads the load instructions (a position 3, a
// force added to 3, an index or a reference value 1; stores not counted).
struct Work {
  double flops = 0.0, loads = 0.0;
  Work& operator+=(const Work& b) {
    flops += b.flops;
    loads += b.loads;
    return *this;
  }
};
Work force_work(const Mesh& mesh, const Elasticity& el);

Energy energy(const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x);
double term_energy(Term t, const Mesh& mesh, const Elasticity& el, std::span<const Vec3> x);

// The dihedral angle at each edge: 0 where the two triangles are coplanar, positive where the
// surface is convex (as everywhere on a sphere).
std::vector<double> dihedral_angles(const Mesh& mesh, std::span<const Vec3> x);

}  // namespace membrane
