#include "membrane/shape.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace membrane {

std::optional<Shape> parse_shape(std::string_view name) {
  if (name == "sphere") return Shape::sphere;
  if (name == "biconcave") return Shape::biconcave;
  return std::nullopt;
}

std::string_view to_string(Shape s) {
  return s == Shape::sphere ? "sphere" : "biconcave";
}

Vec3 evans_fung(const Vec3& unit_point, double diameter) {
  const double s2 = unit_point.x * unit_point.x + unit_point.y * unit_point.y;  // sin^2 t
  const double profile = 0.207 + 2.003 * s2 - 1.123 * s2 * s2;
  return {0.5 * diameter * unit_point.x, 0.5 * diameter * unit_point.y,
          0.25 * diameter * profile * unit_point.z};
}

Vec3 rotate_z_to(const Vec3& axis, const Vec3& v) {
  const Vec3 a = normalized(axis);
  const Vec3 k_sin = cross({0, 0, 1}, a);  // rotation axis times sin of the angle
  const double sin = norm(k_sin), cos = a.z;
  if (sin < 1e-14) return cos > 0 ? v : Vec3{v.x, -v.y, -v.z};  // identity, or pi about x
  const Vec3 k = k_sin / sin;
  return cos * v + sin * cross(k, v) + (1 - cos) * dot(k, v) * k;
}

std::vector<Vec3> make_shape(const Mesh& mesh, Shape shape, double diameter, const Vec3& center,
                             const Vec3& axis) {
  if (!(diameter > 0) || !std::isfinite(diameter))
    throw std::invalid_argument("the diameter must be positive and finite");
  if (shape == Shape::biconcave && !(norm(axis) > 0))
    throw std::invalid_argument("the axis of a biconcave cell must be a non-zero vector");
  std::vector<Vec3> x;
  x.reserve(mesh.unit_points.size());
  for (const Vec3& p : mesh.unit_points) {
    const Vec3 local =
        shape == Shape::sphere ? 0.5 * diameter * p : rotate_z_to(axis, evans_fung(p, diameter));
    x.push_back(center + local);
  }
  return x;
}

Vec3 centroid(std::span<const Vec3> x) {
  Vec3 sum;
  for (const Vec3& p : x)
    sum += p;
  return sum / double(x.size());
}

double volume(const Mesh& mesh, std::span<const Vec3> x) {
  const Vec3 c = centroid(x);
  double six_v = 0;
  for (const auto [i, j, k] : mesh.triangles)
    six_v += dot(x[i] - c, cross(x[j] - c, x[k] - c));
  return six_v / 6;
}

void volume_gradient(const Mesh& mesh, std::span<const Vec3> x, std::span<Vec3> g) {
  const Vec3 c = centroid(x);  // relative positions: the same gradient on a closed mesh
  for (Vec3& v : g)
    v = {};
  for (const auto [i, j, k] : mesh.triangles) {
    const Vec3 xi = x[i] - c, xj = x[j] - c, xk = x[k] - c;
    g[i] += cross(xj, xk) / 6.0;
    g[j] += cross(xk, xi) / 6.0;
    g[k] += cross(xi, xj) / 6.0;
  }
}

double area(const Mesh& mesh, std::span<const Vec3> x) {
  double two_a = 0;
  for (const auto [i, j, k] : mesh.triangles)
    two_a += norm(cross(x[j] - x[i], x[k] - x[i]));
  return two_a / 2;
}

double reduced_volume(double volume, double area) {
  return 6 * std::sqrt(std::numbers::pi) * volume / std::pow(area, 1.5);
}

std::vector<Vec3> vertex_normals(const Mesh& mesh, std::span<const Vec3> x) {
  std::vector<Vec3> n(x.size());
  for (const auto [i, j, k] : mesh.triangles) {
    const Vec3 twice_area_normal = cross(x[j] - x[i], x[k] - x[i]);
    n[i] += twice_area_normal;
    n[j] += twice_area_normal;
    n[k] += twice_area_normal;
  }
  for (Vec3& v : n)
    v = normalized(v);
  return n;
}

double winding_number(const Mesh& mesh, std::span<const Vec3> x, const Vec3& p) {
  double omega = 0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3 a = x[t[0]] - p, b = x[t[1]] - p, c = x[t[2]] - p;
    const double la = norm(a), lb = norm(b), lc = norm(c);
    const double num = dot(a, cross(b, c));
    const double den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
    omega += 2.0 * std::atan2(num, den);
  }
  return omega / (4.0 * std::numbers::pi);
}

}  // namespace membrane
