#pragma once
// Cell shapes on a mesh (model.md section 5) and what they measure: volume, area, reduced volume.
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "membrane/mesh.hpp"
#include "membrane/vec3.hpp"

namespace membrane {

enum class Shape { sphere, biconcave };
std::optional<Shape> parse_shape(std::string_view name);  // "sphere", "biconcave"
std::string_view to_string(Shape s);

// The exact Evans-Fung biconcave disk of diameter D0 (quadrature, model.md section 5).
inline constexpr double biconcave_volume_ratio = 0.19675;     // V / D0^3
inline constexpr double biconcave_area_ratio = 2.19277;       // A / D0^2
inline constexpr double biconcave_reduced_volume = 0.6444;    // 6 sqrt(pi) V / A^(3/2)
inline constexpr double biconcave_centre_thickness = 0.1035;  // / D0, on the thin axis
inline constexpr double biconcave_max_thickness = 0.3281;     // / D0, on the rim

// The Evans-Fung mapping of a unit-sphere point (sin t cos p, sin t sin p, cos t), thin axis z:
// (D0/2 sin t cos p, D0/2 sin t sin p, D0/4 (0.207 + 2.003 sin^2 t - 1.123 sin^4 t) cos t).
Vec3 evans_fung(const Vec3& unit_point, double diameter);

// The rotation that takes the z axis to the unit vector axis (the smallest one, Rodrigues).
Vec3 rotate_z_to(const Vec3& axis, const Vec3& v);

// Vertex positions of a cell of diameter D0 centred at center. The biconcave disk's thin axis
// lies along axis (any non-zero vector; the paper's cells face the flow, axis = x); a sphere
// ignores axis.
std::vector<Vec3> make_shape(const Mesh& mesh, Shape shape, double diameter, const Vec3& center,
                             const Vec3& axis = {1, 0, 0});

// The enclosed volume V = (1/6) sum over triangles of a . (b x c), with a, b, c taken relative to
// the vertex centroid (the same V, less round-off far from the origin).
double volume(const Mesh& mesh, std::span<const Vec3> x);
double area(const Mesh& mesh, std::span<const Vec3> x);
// dV/dX_i = (1/6) sum over the triangles (i, j, k) around i of X_j x X_k (model.md section 5),
// into g (one per vertex). They sum to zero: V does not change under a translation.
void volume_gradient(const Mesh& mesh, std::span<const Vec3> x, std::span<Vec3> g);
// 6 sqrt(pi) V / A^(3/2): 1 for a sphere.
double reduced_volume(double volume, double area);
Vec3 centroid(std::span<const Vec3> x);  // mean of the vertices
// The generalised winding number of the closed surface around p: the solid angle the triangles
// subtend at p over 4 pi (Van Oosterom & Strackee 1983); 1 inside, 0 outside, 1/2 on the surface.
double winding_number(const Mesh& mesh, std::span<const Vec3> x, const Vec3& p);
// Unit normal per vertex: the mean of the normals of its triangles weighted by their areas.
std::vector<Vec3> vertex_normals(const Mesh& mesh, std::span<const Vec3> x);

}  // namespace membrane
