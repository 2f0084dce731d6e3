#include "io/case.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <utility>

#include "fluid/phase_field.hpp"
#include "fluid/stability.hpp"
#include "membrane/mesh.hpp"

namespace io {
namespace {

// ---------------------------------------------------------------------------------------------
// The sections and keys of this version, in the order to_toml writes them.

struct SectionSpec {
  std::string_view name;
  std::vector<std::string_view> keys;
};

const std::vector<SectionSpec>& section_specs() {
  static const std::vector<SectionSpec> specs = {
      {"lattice", {"nx", "ny", "nz"}},
      {"fluid",
       {"viscosity_outer", "viscosity_inner", "viscosity_membrane", "pressure_drop", "body_force"}},
      {"phase_field", {"a", "b", "temperature", "kappa", "initial"}},
      {"boundary", {"y", "z"}},
      {"pipe",
       {"shape", "diameter", "center", "points_per_ring", "point_spacing", "forcing_iterations",
        "flux_correction", "constriction"}},
      {"cell",
       {"shape", "diameter", "center", "subdivisions", "axis", "stretch_modulus",
        "local_area_modulus", "global_area_modulus", "volume_modulus", "bending_modulus"}},
      {"coupling", {"vertex_velocity", "volume_correction"}},
      {"similarity", {"factor"}},
      {"units", {"cell_diameter_um", "plasma_viscosity_pa_s", "density_kg_m3"}},
      {"run", {"steps", "output_every", "snapshot_every", "checkpoint_every", "threads"}},
      {"output", {"directory", "profiles"}},
  };
  return specs;
}

// Parts of the case file that exist in the documentation but come in a later release.
constexpr std::array<std::string_view, 0> later_sections = {};
const std::vector<std::string_view> constriction_keys = {"start", "half_length", "min_diameter"};

constexpr std::array<std::pair<std::string_view, BoxFace>, 2> box_face_names = {{
    {"wall", BoxFace::wall},
    {"periodic", BoxFace::periodic},
}};
constexpr std::array<std::pair<std::string_view, geometry::PipeShape>, 2> pipe_shape_names = {{
    {"circular", geometry::PipeShape::circular},
    {"square", geometry::PipeShape::square},
}};
constexpr std::array<std::pair<std::string_view, membrane::Shape>, 2> cell_shape_names = {{
    {"biconcave", membrane::Shape::biconcave},
    {"sphere", membrane::Shape::sphere},
}};
constexpr std::array<std::pair<std::string_view, VertexVelocity>, 3> vertex_velocity_names = {{
    {"time_centred", VertexVelocity::time_centred},
    {"streamed", VertexVelocity::streamed},
    {"eq25", VertexVelocity::eq25},
}};
constexpr std::array<std::pair<std::string_view, InitialPhase>, 4> initial_phase_names = {{
    {"outer", InitialPhase::outer},
    {"inner", InitialPhase::inner},
    {"two_layer_y", InitialPhase::two_layer_y},
    {"two_layer_z", InitialPhase::two_layer_z},
}};

// ---------------------------------------------------------------------------------------------
// Formatting values: for messages (always one line) and for floats in to_toml.

std::string join(const std::vector<std::string_view>& items) {
  std::string out;
  for (std::string_view item : items) {
    if (!out.empty()) out += ", ";
    out += item;
  }
  return out;
}

std::string section_names() {
  std::vector<std::string_view> names;
  for (const SectionSpec& s : section_specs())
    names.push_back(s.name);
  return join(names);
}

// A TOML basic string with every control character escaped.
std::string quote(std::string_view s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (u < 0x20 || u == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04X", static_cast<unsigned>(u));
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

// Shortest text that reads back as the same double (std::to_chars), with a plain exponent:
// 1e-5, not 1e-05.
std::string shortest(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, res.ptr);
  const auto e = s.find('e');
  if (e != std::string::npos) {
    std::size_t digits = e + 1;
    if (digits < s.size() && (s[digits] == '-' || s[digits] == '+')) ++digits;
    while (digits + 1 < s.size() && s[digits] == '0')
      s.erase(digits, 1);
  }
  return s;
}

// A double as a TOML float: shortest and exact, never mistaken for an integer (2.0, not 2).
std::string format_double(double v) {
  std::string s = shortest(v);
  if (std::isfinite(v) && s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string four_digits(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string format_value(const toml::node& n) {
  if (const auto* s = n.as_string()) return quote(s->get());
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  if (const auto* d = n.as_floating_point()) return format_double(d->get());
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (const toml::node& item : *a)
      out += (out.size() > 1 ? ", " : "") + format_value(item);
    return out + "]";
  }
  if (const auto* t = n.as_table()) {
    std::string out = "{";
    for (const auto& [key, item] : *t) {
      out += (out.size() > 1 ? ", " : " ") + std::string(key.str()) + " = " + format_value(item);
    }
    return out + (out.size() > 1 ? " }" : "}");
  }
  std::ostringstream os;  // dates and times print on one line
  n.visit([&os](const auto& v) { os << v; });
  return os.str();
}

// Control characters (from a TOML library message or a command line) never reach the user's
// one-line error.
std::string one_line(std::string_view s) {
  std::string out(s);
  for (char& ch : out) {
    if (static_cast<unsigned char>(ch) < 0x20) ch = ' ';
  }
  return out;
}

[[noreturn]] void fail(std::string_view key, const std::string& value, std::string_view what) {
  throw InputError("key '" + std::string(key) + "' = " + value + ": " + std::string(what));
}

// ---------------------------------------------------------------------------------------------
// Reading one section, with the checks of its values (type and range).

// An allowed interval of floating-point values; infinite ends are not printed.
struct Range {
  double lower;
  bool lower_exclusive;
  double upper;
  std::string_view upper_reason;  // printed in parentheses after the upper bound

  bool contains(double v) const { return (lower_exclusive ? v > lower : v >= lower) && v <= upper; }
  std::string describe() const {
    std::string out;
    if (std::isfinite(lower)) out += (lower_exclusive ? "> " : ">= ") + shortest(lower);
    if (std::isfinite(upper)) {
      out += (out.empty() ? "<= " : " and <= ") + shortest(upper);
      if (!upper_reason.empty()) out += " (" + std::string(upper_reason) + ")";
    }
    return out;
  }
};

constexpr double infinity = std::numeric_limits<double>::infinity();
const Range any_number{-infinity, false, infinity, ""};
const Range positive{0.0, true, infinity, ""};
const Range non_negative{0.0, false, infinity, ""};
const Range viscosity_range{0.0, true, fluid::max_stable_viscosity,
                            "stability bound of the explicit viscous term"};

class SectionReader {
 public:
  // table is null when the section is absent (every key keeps its default).
  SectionReader(const toml::table* table, std::string_view section)
      : table_(table), section_(section) {}

  // An integer >= min that fits in T; floats are not integers.
  template <typename T>
  T get_int(std::string_view key, T fallback, T min) const {
    const toml::node* n = find(key);
    if (!n) return fallback;
    const auto* i = n->as_integer();
    if (!i || i->get() < min) {
      fail(dotted(key), format_value(*n), "must be an integer >= " + std::to_string(min));
    }
    if (i->get() > std::numeric_limits<T>::max()) {
      fail(dotted(key), format_value(*n),
           "must be an integer <= " + std::to_string(std::numeric_limits<T>::max()));
    }
    return static_cast<T>(i->get());
  }

  // A finite number in range; integers are accepted.
  double get_double(std::string_view key, double fallback, const Range& range) const {
    const toml::node* n = find(key);
    if (!n) return fallback;
    const std::string allowed = range.describe();
    const auto v = number(*n);
    if (!v || !std::isfinite(*v)) {
      fail(dotted(key), format_value(*n),
           "must be a finite number" + (allowed.empty() ? "" : " " + allowed));
    }
    if (!range.contains(*v)) fail(dotted(key), format_value(*n), "must be " + allowed);
    return *v;
  }

  // A non-empty string without control characters (those would not survive to_toml).
  std::string get_string(std::string_view key, const std::string& fallback) const {
    const toml::node* n = find(key);
    if (!n) return fallback;
    const auto* s = n->as_string();
    if (!s || s->get().empty() || one_line(s->get()) != s->get()) {
      fail(dotted(key), format_value(*n), "must be a non-empty string without control characters");
    }
    return s->get();
  }

  bool get_bool(std::string_view key, bool fallback) const {
    const toml::node* n = find(key);
    if (!n) return fallback;
    const auto* b = n->as_boolean();
    if (!b) fail(dotted(key), format_value(*n), "must be true or false");
    return b->get();
  }

  // An array of N finite numbers; `what` names them in the message ("(y, z)").
  template <std::size_t N>
  std::array<double, N> get_vec(std::string_view key, const std::array<double, N>& fallback,
                                std::string_view what = "") const {
    const toml::node* n = find(key);
    if (!n) return fallback;
    const auto* a = n->as_array();
    std::array<double, N> out{};
    bool ok = a && a->size() == out.size();
    for (std::size_t k = 0; ok && k < out.size(); ++k) {
      const auto v = number(*a->get(k));
      ok = v && std::isfinite(*v);
      if (ok) out[k] = *v;
    }
    if (!ok) {
      fail(dotted(key), format_value(*n),
           "must be an array of " + std::to_string(N) + " finite numbers" +
               (what.empty() ? "" : " " + std::string(what)));
    }
    return out;
  }

  bool has(std::string_view key) const { return find(key) != nullptr; }
  // A key that must be given.
  void require(std::string_view key, std::string_view what) const {
    if (!has(key)) {
      throw InputError("key '" + dotted(key) + "' is missing: " + std::string(what));
    }
  }

  // One of the names of an enumeration.
  template <typename E, std::size_t N>
  E get_choice(std::string_view key, E fallback,
               const std::array<std::pair<std::string_view, E>, N>& names) const {
    const toml::node* n = find(key);
    if (!n) return fallback;
    if (const auto* s = n->as_string()) {
      for (const auto& [name, value] : names) {
        if (s->get() == name) return value;
      }
    }
    std::string allowed;
    for (const auto& entry : names)
      allowed += (allowed.empty() ? "" : ", ") + quote(entry.first);
    fail(dotted(key), format_value(*n), "must be one of " + allowed);
  }

 private:
  std::string dotted(std::string_view key) const {
    return std::string(section_) + "." + std::string(key);
  }
  const toml::node* find(std::string_view key) const { return table_ ? table_->get(key) : nullptr; }
  static std::optional<double> number(const toml::node& n) {
    if (const auto* d = n.as_floating_point()) return d->get();
    if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
    return std::nullopt;
  }

  const toml::table* table_;
  std::string_view section_;
};

// Every key of the table is one of `keys`; name is the section as messages show it.
void check_key(const std::string& name, std::string_view key, const toml::node& value,
               const std::vector<std::string_view>& keys) {
  if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
    throw InputError("unknown key '" + name + "." + std::string(key) + "' = " +
                     format_value(value) + "; allowed keys of [" + name + "]: " + join(keys));
  }
}
void check_keys(const toml::table& table, const std::string& name,
                const std::vector<std::string_view>& keys) {
  for (const auto& [key, value] : table)
    check_key(name, key.str(), value, keys);
}

// Rejects what this version does not know: unknown sections and keys, and the parts of the
// case file that come in a later release.
void check_known(const toml::table& root) {
  for (const auto& [key, node] : root) {
    const std::string_view name = key.str();
    for (std::string_view later : later_sections) {
      if (name == later) {
        throw InputError("section [" + std::string(name) +
                         "] is not available in this version (it comes in a later release); "
                         "allowed sections: " +
                         section_names());
      }
    }
    const SectionSpec* spec = nullptr;
    for (const SectionSpec& s : section_specs()) {
      if (s.name == name) spec = &s;
    }
    if (!spec) {
      if (node.is_table()) {
        throw InputError("unknown section [" + std::string(name) +
                         "]; allowed sections: " + section_names());
      }
      throw InputError("unknown top-level key '" + std::string(name) + "' = " + format_value(node) +
                       "; keys belong in a section: " + section_names());
    }
    if (name == "cell") {
      const toml::array* cells = node.as_array();
      if (!cells || !cells->is_array_of_tables()) {
        fail(name, format_value(node), "must be one or more sections [[cell]]");
      }
      for (std::size_t k = 0; k < cells->size(); ++k)
        check_keys(*cells->get(k)->as_table(), "cell[" + std::to_string(k) + "]", spec->keys);
      continue;
    }
    const toml::table* section = node.as_table();
    if (!section) {
      fail(name, format_value(node), "must be a section [" + std::string(name) + "] (a table)");
    }
    for (const auto& [sub_key, sub_node] : *section) {
      const std::string dotted = std::string(name) + "." + std::string(sub_key.str());
      if (name == "pipe" && sub_key.str() == "constriction") {
        const toml::table* sub = sub_node.as_table();
        if (!sub) fail(dotted, format_value(sub_node), "must be a section [pipe.constriction]");
        check_keys(*sub, dotted, constriction_keys);
        continue;
      }
      check_key(std::string(name), sub_key.str(), sub_node, spec->keys);
    }
  }
}

// The case from a parsed table: unknown parts, types and ranges (not the cross-field checks).
Case read_case(const toml::table& root) {
  check_known(root);
  const auto section = [&root](std::string_view name) {
    return SectionReader(root.get_as<toml::table>(name), name);
  };
  Case c;

  const SectionReader lattice = section("lattice");
  c.lattice.nx = lattice.get_int("nx", c.lattice.nx, 1);
  c.lattice.ny = lattice.get_int("ny", c.lattice.ny, 1);
  c.lattice.nz = lattice.get_int("nz", c.lattice.nz, 1);

  const SectionReader fluid = section("fluid");
  FluidSection& f = c.fluid;
  f.viscosity_outer = fluid.get_double("viscosity_outer", f.viscosity_outer, viscosity_range);
  f.viscosity_inner = fluid.get_double("viscosity_inner", f.viscosity_inner, viscosity_range);
  f.viscosity_membrane =
      fluid.get_double("viscosity_membrane", f.viscosity_membrane, viscosity_range);
  f.pressure_drop = fluid.get_double("pressure_drop", f.pressure_drop, any_number);
  f.body_force = fluid.get_vec("body_force", f.body_force);

  const SectionReader phase = section("phase_field");
  PhaseFieldSection& p = c.phase_field;
  p.a = phase.get_double("a", p.a, positive);
  p.b = phase.get_double("b", p.b, positive);
  p.temperature = phase.get_double("temperature", p.temperature, positive);
  p.kappa = phase.get_double("kappa", p.kappa, non_negative);
  p.initial = phase.get_choice("initial", p.initial, initial_phase_names);

  const SectionReader boundary = section("boundary");
  c.boundary.y = boundary.get_choice("y", c.boundary.y, box_face_names);
  c.boundary.z = boundary.get_choice("z", c.boundary.z, box_face_names);

  if (const toml::table* pt = root.get_as<toml::table>("pipe")) {
    const SectionReader pipe(pt, "pipe");
    PipeSection ps;
    ps.shape = pipe.get_choice("shape", ps.shape, pipe_shape_names);
    pipe.require("diameter", "the pipe's diameter Dmax (or side), a number > 0");
    ps.diameter = pipe.get_double("diameter", ps.diameter, positive);
    ps.center = pipe.get_vec(
        "center", std::array<double, 2>{0.5 * (c.lattice.ny - 1), 0.5 * (c.lattice.nz - 1)},
        "(y, z)");  // the box centre
    if (pipe.has("points_per_ring") && pipe.has("point_spacing")) {
      throw InputError(
          "keys 'pipe.points_per_ring' and 'pipe.point_spacing' are both given: "
          "set exactly one of them");
    }
    ps.points_per_ring = pipe.get_int("points_per_ring", 0, 3);
    const Range spacing{0.0, true, max_point_spacing, "a wider spacing leaks"};
    ps.point_spacing =
        ps.points_per_ring > 0 ? 0.0 : pipe.get_double("point_spacing", 1.0, spacing);
    ps.forcing_iterations = pipe.get_int("forcing_iterations", ps.forcing_iterations, 0);
    if (ps.forcing_iterations > 100) {
      fail("pipe.forcing_iterations", std::to_string(ps.forcing_iterations),
           "must be an integer from 0 to 100");
    }
    ps.flux_correction = pipe.get_bool("flux_correction", ps.flux_correction);
    if (const toml::table* ct = pt->get_as<toml::table>("constriction")) {
      const SectionReader con(ct, "pipe.constriction");
      ConstrictionSection cs;
      for (std::string_view k : constriction_keys)
        con.require(k, "a constriction needs start, half_length and min_diameter");
      cs.start = con.get_double("start", 0.0, non_negative);
      cs.half_length = con.get_double("half_length", 0.0, positive);
      cs.min_diameter = con.get_double("min_diameter", 0.0, positive);
      ps.constriction = cs;
    }
    c.pipe = ps;
  }

  if (const toml::array* cells = root.get_as<toml::array>("cell")) {
    for (std::size_t k = 0; k < cells->size(); ++k) {
      const std::string name = "cell[" + std::to_string(k) + "]";
      const SectionReader cell(cells->get(k)->as_table(), name);
      CellSection cs;
      cs.shape = cell.get_choice("shape", cs.shape, cell_shape_names);
      cs.diameter = cell.get_double("diameter", cs.diameter,
                                    {2.0, false, infinity, ""});  // >= 2 lattice cells
      cell.require("center", "a cell needs its centre [x, y, z]");
      cs.center = cell.get_vec("center", cs.center, "(x, y, z)");
      cs.subdivisions = cell.get_int("subdivisions", cs.subdivisions, 0);
      if (cs.subdivisions > membrane::max_subdivisions) {
        fail(name + ".subdivisions", std::to_string(cs.subdivisions),
             "must be an integer from 0 to " + std::to_string(membrane::max_subdivisions));
      }
      cs.axis = cell.get_vec("axis", cs.axis, "(x, y, z)");
      if (cs.axis[0] == 0 && cs.axis[1] == 0 && cs.axis[2] == 0) {
        fail(name + ".axis", "[0.0, 0.0, 0.0]", "must be a non-zero vector");
      }
      cs.stretch_modulus = cell.get_double("stretch_modulus", cs.stretch_modulus, positive);
      cs.local_area_modulus =
          cell.get_double("local_area_modulus", cs.local_area_modulus, positive);
      cs.global_area_modulus =
          cell.get_double("global_area_modulus", cs.global_area_modulus, positive);
      cs.volume_modulus = cell.get_double("volume_modulus", cs.volume_modulus, positive);
      cs.bending_modulus = cell.get_double("bending_modulus", cs.bending_modulus, non_negative);
      c.cells.push_back(cs);
    }
  }
  c.coupling.vertex_velocity =
      section("coupling")
          .get_choice("vertex_velocity", c.coupling.vertex_velocity, vertex_velocity_names);
  c.coupling.volume_correction =
      section("coupling").get_bool("volume_correction", c.coupling.volume_correction);
  c.similarity.factor = section("similarity").get_double("factor", 1.0, positive);
  if (root.contains("units")) {
    const SectionReader units = section("units");
    UnitsSection u;
    const char* what = "[units] needs all of cell_diameter_um, plasma_viscosity_pa_s, density_kg_m3";
    for (const char* key : {"cell_diameter_um", "plasma_viscosity_pa_s", "density_kg_m3"})
      units.require(key, what);
    u.cell_diameter_um = units.get_double("cell_diameter_um", 0.0, positive);
    u.plasma_viscosity_pa_s = units.get_double("plasma_viscosity_pa_s", 0.0, positive);
    u.density_kg_m3 = units.get_double("density_kg_m3", 0.0, positive);
    c.units = u;
  }

  const SectionReader run = section("run");
  c.run.steps = run.get_int("steps", c.run.steps, 1L);
  c.run.output_every = run.get_int("output_every", c.run.output_every, 1L);
  c.run.snapshot_every = run.get_int("snapshot_every", c.run.snapshot_every, 0L);
  c.run.checkpoint_every = run.get_int("checkpoint_every", c.run.checkpoint_every, 0L);
  c.run.threads = run.get_int("threads", c.run.threads, 0);

  const SectionReader output = section("output");
  c.output.directory = output.get_string("directory", c.output.directory);
  c.output.profiles = output.get_bool("profiles", c.output.profiles);
  return c;
}

// The pipe fits in the box with the kernel's reach, its constriction lies in the box and
// narrows it, and its wall points are close enough together.
void check_pipe(const Case& c) {
  const PipeSection& ps = *c.pipe;
  const double half = 0.5 * ps.diameter;
  const int n[2] = {c.lattice.ny, c.lattice.nz};
  for (int a = 0; a < 2; ++a) {
    const double lo = ps.center[a] - half - kernel_reach, hi = ps.center[a] + half + kernel_reach;
    if (lo < 0 || hi > n[a] - 1) {
      fail("pipe.diameter", format_double(ps.diameter),
           std::string("the pipe and the kernel's reach (") + shortest(kernel_reach) +
               ") must fit in the box: along " + "yz"[a] + " they span " + four_digits(lo) +
               " to " + four_digits(hi) + ", the nodes 0 to " + std::to_string(n[a] - 1));
    }
  }
  if (ps.constriction) {
    const ConstrictionSection& k = *ps.constriction;
    if (k.start + 2 * k.half_length > c.lattice.nx) {
      fail("pipe.constriction.half_length", format_double(k.half_length),
           "the constriction from start = " + format_double(k.start) +
               " to start + 2 half_length = " + four_digits(k.start + 2 * k.half_length) +
               " must lie inside the box, x <= nx = " + std::to_string(c.lattice.nx));
    }
    if (k.min_diameter > ps.diameter) {
      fail("pipe.constriction.min_diameter", format_double(k.min_diameter),
           "must be > 0 and <= pipe.diameter = " + format_double(ps.diameter));
    }
  }
  if (ps.points_per_ring > 0) {
    // The widest section, Dmax, has the widest spacing.
    const double widest =
        (ps.shape == geometry::PipeShape::circular ? std::numbers::pi : 4.0) * ps.diameter;
    const double spacing = widest / ps.points_per_ring;
    if (spacing > max_point_spacing) {
      fail("pipe.points_per_ring", std::to_string(ps.points_per_ring),
           "gives a spacing of " + four_digits(spacing) + " along the wall, over " +
               shortest(max_point_spacing) + " (the wall leaks): use at least " +
               std::to_string(int(std::ceil(widest / max_point_spacing))) +
               " points or point_spacing");
    }
  }
}

std::string point_text(const membrane::Vec3& p) {
  return "(" + four_digits(p.x) + ", " + four_digits(p.y) + ", " + four_digits(p.z) + ")";
}

std::string center_text(const CellSection& cell) {
  return "[" + format_double(cell.center[0]) + ", " + format_double(cell.center[1]) + ", " +
         format_double(cell.center[2]) + "]";
}

// Every vertex of every cell has cell_clearance from the pipe's wall and the box walls, a cell
// is shorter than the periodic box, and no two cells overlap (also across the periodic x
// boundary): no vertex of one lies inside the other or closer than one lattice unit to it.
void check_cells(const Case& c) {
  std::vector<std::vector<membrane::Vec3>> shapes;
  std::vector<membrane::Mesh> meshes;
  const std::optional<geometry::Pipe> pipe =
      c.pipe ? std::optional<geometry::Pipe>(make_pipe(c)) : std::nullopt;
  for (std::size_t k = 0; k < c.cells.size(); ++k) {
    const CellSection& cell = c.cells[k];
    const std::string key = "cell[" + std::to_string(k) + "].center";
    meshes.push_back(membrane::octahedron_sphere(cell.subdivisions));
    shapes.push_back(initial_vertices(cell));
    membrane::Vec3 lo{infinity, infinity, infinity}, hi{-infinity, -infinity, -infinity};
    for (const membrane::Vec3& v : shapes.back()) {
      lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
      hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
      const double gap[2][2] = {{v.y + 0.5, c.lattice.ny - 0.5 - v.y},
                                {v.z + 0.5, c.lattice.nz - 0.5 - v.z}};
      const bool wall[2] = {c.boundary.y == BoxFace::wall, c.boundary.z == BoxFace::wall};
      for (int a = 0; a < 2; ++a) {
        if (wall[a] && std::min(gap[a][0], gap[a][1]) < cell_clearance) {
          fail(key, center_text(cell),
               std::string("the cell's vertex at ") + point_text(v) + " is " +
                   four_digits(std::min(gap[a][0], gap[a][1])) + " from the box wall normal to " +
                   "yz"[a] + "; every vertex needs " + shortest(cell_clearance) +
                   " lattice units of clearance");
        }
      }
      if (pipe) {
        const double d = -geometry::wall_distance(*pipe, v.x, v.y, v.z);
        if (d < cell_clearance) {
          fail(key, center_text(cell),
               "the cell's vertex at " + point_text(v) + " is " +
                   (d < 0 ? "outside the pipe wall" : four_digits(d) + " from the pipe wall") +
                   "; every vertex needs " + shortest(cell_clearance) +
                   " lattice units of clearance from the wall points (D0 = " +
                   format_double(cell.diameter) + ", pipe size there " +
                   four_digits(geometry::size_at(*pipe, v.x)) + ")");
        }
      }
    }
    const bool too_wide = (c.boundary.y == BoxFace::periodic && hi.y - lo.y > c.lattice.ny - 2.0) ||
                          (c.boundary.z == BoxFace::periodic && hi.z - lo.z > c.lattice.nz - 2.0);
    if (too_wide) {
      fail("cell[" + std::to_string(k) + "].diameter", format_double(cell.diameter),
           "the cell must be shorter than n - 2 along a periodic y or z axis (it would touch "
           "its own image)");
    }
    if (hi.x - lo.x > c.lattice.nx - 2.0) {
      fail("cell[" + std::to_string(k) + "].diameter", format_double(cell.diameter),
           "the cell spans " + four_digits(hi.x - lo.x) +
               " along x: it must be shorter than nx - 2 = " + std::to_string(c.lattice.nx - 2) +
               " (the periodic box)");
    }
  }
  for (std::size_t k = 0; k < shapes.size(); ++k)
    for (std::size_t j = 0; j < k; ++j)
      for (double shift : {-double(c.lattice.nx), 0.0, double(c.lattice.nx)}) {
        std::vector<membrane::Vec3> other = shapes[j];
        for (membrane::Vec3& v : other)
          v.x += shift;
        bool overlap = false;
        for (const membrane::Vec3& v : shapes[k]) {
          overlap = overlap || membrane::winding_number(meshes[j], other, v) > 0.5;
          for (const membrane::Vec3& w : other)
            overlap = overlap || membrane::norm(v - w) < 1.0;
        }
        for (const membrane::Vec3& w : other)
          overlap = overlap || membrane::winding_number(meshes[k], shapes[k], w) > 0.5;
        if (overlap) {
          fail("cell[" + std::to_string(k) + "].center", center_text(c.cells[k]),
               "the cell overlaps cell[" + std::to_string(j) + "] at " + center_text(c.cells[j]) +
                   " (a vertex inside the other cell or closer than 1 to one of its vertices)");
        }
      }
}

// The conditions between fields; the single values are already in range.
void check_cross_fields(const Case& c) {
  const PhaseFieldSection& p = c.phase_field;
  if (!fluid::has_coexistence(
          {.a = p.a, .b = p.b, .temperature = p.temperature, .kappa = p.kappa})) {
    fail("phase_field.temperature", format_double(p.temperature),
         "a = " + format_double(p.a) + ", b = " + format_double(p.b) +
             " and this temperature admit no two coexisting phases; the temperature must be "
             "below the critical value 8 a / (27 b) = " +
             four_digits(8.0 * p.a / (27.0 * p.b)));
  }
  const auto need_nodes = [](std::string_view key, int nodes, int min, std::string_view why) {
    if (nodes < min) {
      fail(key, std::to_string(nodes),
           "must be >= " + std::to_string(min) + " " + std::string(why));
    }
  };
  if (c.boundary.y == BoxFace::wall) {
    need_nodes("lattice.ny", c.lattice.ny, 2, "when boundary.y = \"wall\"");
  }
  if (c.boundary.z == BoxFace::wall) {
    need_nodes("lattice.nz", c.lattice.nz, 2, "when boundary.z = \"wall\"");
  }
  if (c.pipe) check_pipe(c);
  check_cells(c);
  if (c.units && c.cells.empty()) {
    fail("units.cell_diameter_um", format_double(c.units->cell_diameter_um),
         "[units] sets the lattice spacing from the first cell's diameter: the case needs a "
         "[[cell]]");
  }
  if (p.initial == InitialPhase::two_layer_y) {
    need_nodes("lattice.ny", c.lattice.ny, 4, "when phase_field.initial = \"two_layer_y\"");
  }
  if (p.initial == InitialPhase::two_layer_z) {
    need_nodes("lattice.nz", c.lattice.nz, 4, "when phase_field.initial = \"two_layer_z\"");
  }
}

// The [pipe] section: only the spacing key in use; an empty table when there is no pipe.
toml::table pipe_table(const Case& c) {
  if (!c.pipe) return {};
  const PipeSection& ps = *c.pipe;
  toml::table t{{"shape", std::string(to_string(ps.shape))},
                {"diameter", ps.diameter},
                {"center", toml::array{ps.center[0], ps.center[1]}},
                {"forcing_iterations", std::int64_t{ps.forcing_iterations}},
                {"flux_correction", ps.flux_correction}};
  if (ps.points_per_ring > 0) {
    t.insert("points_per_ring", std::int64_t{ps.points_per_ring});
  } else {
    t.insert("point_spacing", ps.point_spacing);
  }
  if (ps.constriction) {
    t.insert("constriction", toml::table{{"start", ps.constriction->start},
                                         {"half_length", ps.constriction->half_length},
                                         {"min_diameter", ps.constriction->min_diameter}});
  }
  return t;
}

toml::table to_table(const Case& c) {
  const auto& bf = c.fluid.body_force;
  toml::table root{
      {"lattice", toml::table{{"nx", std::int64_t{c.lattice.nx}},
                              {"ny", std::int64_t{c.lattice.ny}},
                              {"nz", std::int64_t{c.lattice.nz}}}},
      {"fluid", toml::table{{"viscosity_outer", c.fluid.viscosity_outer},
                            {"viscosity_inner", c.fluid.viscosity_inner},
                            {"viscosity_membrane", c.fluid.viscosity_membrane},
                            {"pressure_drop", c.fluid.pressure_drop},
                            {"body_force", toml::array{bf[0], bf[1], bf[2]}}}},
      {"phase_field", toml::table{{"a", c.phase_field.a},
                                  {"b", c.phase_field.b},
                                  {"temperature", c.phase_field.temperature},
                                  {"kappa", c.phase_field.kappa},
                                  {"initial", std::string(to_string(c.phase_field.initial))}}},
      {"boundary", toml::table{{"y", std::string(to_string(c.boundary.y))},
                               {"z", std::string(to_string(c.boundary.z))}}},
      {"run", toml::table{{"steps", std::int64_t{c.run.steps}},
                          {"output_every", std::int64_t{c.run.output_every}},
                          {"snapshot_every", std::int64_t{c.run.snapshot_every}},
                          {"checkpoint_every", std::int64_t{c.run.checkpoint_every}},
                          {"threads", std::int64_t{c.run.threads}}}},
      {"output", toml::table{{"directory", c.output.directory}, {"profiles", c.output.profiles}}},
  };
  if (c.pipe) root.insert("pipe", pipe_table(c));
  if (!c.cells.empty()) {
    toml::array cells;
    for (const CellSection& k : c.cells) {
      cells.push_back(toml::table{{"shape", std::string(membrane::to_string(k.shape))},
                                  {"diameter", k.diameter},
                                  {"center", toml::array{k.center[0], k.center[1], k.center[2]}},
                                  {"subdivisions", std::int64_t{k.subdivisions}},
                                  {"axis", toml::array{k.axis[0], k.axis[1], k.axis[2]}},
                                  {"stretch_modulus", k.stretch_modulus},
                                  {"local_area_modulus", k.local_area_modulus},
                                  {"global_area_modulus", k.global_area_modulus},
                                  {"volume_modulus", k.volume_modulus},
                                  {"bending_modulus", k.bending_modulus}});
    }
    root.insert("cell", std::move(cells));
  }
  if (!c.cells.empty() || c.coupling != CouplingSection{}) {
    root.insert("coupling",
                toml::table{{"vertex_velocity", std::string(to_string(c.coupling.vertex_velocity))},
                            {"volume_correction", c.coupling.volume_correction}});
  }
  if (c.similarity.factor != 1.0)
    root.insert("similarity", toml::table{{"factor", c.similarity.factor}});
  if (c.units) {
    root.insert("units", toml::table{{"cell_diameter_um", c.units->cell_diameter_um},
                                     {"plasma_viscosity_pa_s", c.units->plasma_viscosity_pa_s},
                                     {"density_kg_m3", c.units->density_kg_m3}});
  }
  return root;
}

// ---------------------------------------------------------------------------------------------
// Overrides.

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t") - first + 1);
}

// Sets one "dotted.key=value" in the parsed case, creating the sections on the way.
void apply_override(toml::table& root, const std::string& text) {
  const std::string where = "option --set '" + one_line(text) + "'";
  const auto eq = text.find('=');
  std::vector<std::string> path;
  if (eq != std::string::npos) {
    const std::string_view key = trim(std::string_view(text).substr(0, eq));
    for (std::size_t start = 0;;) {
      const auto dot = key.find('.', start);
      path.emplace_back(trim(key.substr(start, dot - start)));
      if (dot == std::string_view::npos) break;
      start = dot + 1;
    }
  }
  bool well_formed = path.size() >= 2;
  for (const std::string& part : path)
    well_formed = well_formed && !part.empty();
  if (!well_formed) {
    throw InputError(where +
                     ": expected KEY=VALUE with a dotted key such as fluid.pressure_drop=1e-5");
  }

  // "cell[1].diameter" is "cell.1.diameter": the second [[cell]].
  std::vector<std::string> parts;
  for (const std::string& part : path) {
    const auto open = part.find('[');
    if (open != std::string::npos && open > 0 && part.back() == ']') {
      parts.push_back(part.substr(0, open));
      parts.push_back(part.substr(open + 1, part.size() - open - 2));
    } else {
      parts.push_back(part);
    }
  }
  path = parts;

  toml::table* table = &root;
  std::string prefix;
  for (std::size_t k = 0; k + 1 < path.size(); ++k) {
    prefix += (k ? "." : "") + path[k];
    toml::node* next = table->get(path[k]);
    if (!next) next = &table->insert(path[k], toml::table{}).first->second;
    if (toml::array* items = next->as_array(); items && k + 2 < path.size()) {
      // An element of an array of sections, by its index.
      const std::string& index = path[++k];
      std::size_t n = 0;
      const auto [end, ec] = std::from_chars(index.data(), index.data() + index.size(), n);
      if (ec != std::errc() || end != index.data() + index.size() || n >= items->size()) {
        throw InputError(where + ": '" + prefix + "' holds " + std::to_string(items->size()) +
                         " section(s), numbered from 0; '" + index + "' is not one of them");
      }
      prefix += "." + index;
      next = items->get(n);
    }
    if (next->is_array_of_tables()) {
      throw InputError(where + ": '" + prefix + "' is a list of [[" + prefix +
                       "]] sections: name one by its index, such as " + prefix + ".0." +
                       path.back());
    }
    table = next->as_table();
    if (!table) throw InputError(where + ": '" + prefix + "' is a value, not a section");
  }

  const std::string value(trim(std::string_view(text).substr(eq + 1)));
  try {
    toml::table parsed = toml::parse("v = " + value);
    if (toml::node* v = parsed.get("v"); v && parsed.size() == 1) {
      table->insert_or_assign(path.back(), std::move(*v));
      return;
    }
  } catch (const toml::parse_error&) {
    // not a TOML value: taken as a plain string
  }
  table->insert_or_assign(path.back(), value);
}

}  // namespace

// -----------------------------------------------------------------------------------------------

Case default_case() {
  return Case{};
}

Case parse_case(std::string_view toml_text, std::string_view name,
                const std::vector<std::string>& overrides) {
  const std::string prefix = "case " + one_line(name) + ": ";
  toml::table root;
  try {
    root = toml::parse(toml_text, std::string(name));
  } catch (const toml::parse_error& e) {
    throw InputError(prefix + "TOML syntax error at line " + std::to_string(e.source().begin.line) +
                     ", column " + std::to_string(e.source().begin.column) + ": " +
                     one_line(e.description()));
  }
  for (const std::string& o : overrides)
    apply_override(root, o);
  try {
    Case c = read_case(root);
    check_cross_fields(c);
    return c;
  } catch (const InputError& e) {
    throw InputError(prefix + e.what());
  }
}

Case load_case(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  if (!in || std::filesystem::is_directory(path, ec)) {
    throw InputError("case file '" + one_line(path) + "': cannot be read");
  }
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (in.bad()) throw InputError("case file '" + one_line(path) + "': cannot be read");
  return parse_case(text, path, overrides);
}

Case default_case_with(const std::vector<std::string>& overrides) {
  return parse_case(to_toml(default_case()), "default", overrides);
}

std::string_view builtin_case_text() {
  // Lengths are half the paper's (Lx 105 -> 52, Dmax 49.6 -> 24.8, Dmin 19.2 -> 9.6, Lp 40 -> 20,
  // Ls 10 -> 5, D0 22 -> 11, start 0.1 Lx); the viscosities are 4 x the paper's (same ratio
  // 0.2397), which lowers Re 4 x at equal speed. The unscaled drive gives U_max = 4.10e-4 (twice
  // the paper's 2.05e-4, the paper's Re at half the D0, before the 4 x viscosity), the unscaled
  // moduli keep the paper's capillary number Ca = mu_A U_max D0^2 / K = 171 (U_max of the inlet
  // section as if the pipe were straight; the constriction holds most of the pressure drop and the
  // cell moves at about 0.11 U_max in the wide part). The similarity factor 20 then runs it 20 x
  // faster at the same Ca: U_max = 8.2e-3, the cell at 9.2e-4 in the wide part, Re from the cell's
  // velocity 0.28 (about 2.5 in the throat). Two choices beyond the paper keep the cell's volume
  // within the 5 % limit through the passage at this coarse resolution: a bending modulus equal
  // to the others (the 258-vertex mesh of a D0 = 11 cell folds at the poles of its thin axis
  // without it) and the pipe's flux correction (without it the throat's wall force is not
  // divergence-free and the cell inflates as it leaves the throat); with neither, or with only
  // the bending, the run stops at a volume drift of 5 % near step 13300 or 15000.
  return R"(# The built-in default case: the paper's constricted circular pipe with one cell at half
# resolution, viscosities x4, similarity factor 20 (see README, "The default case").
[lattice]
nx = 52
ny = 32
nz = 32

[fluid]
viscosity_outer = 0.1572
viscosity_inner = 0.03768
viscosity_membrane = 0.03768
pressure_drop = 8.716e-5

[boundary]
y = "wall"
z = "wall"

[pipe]
shape = "circular"
diameter = 24.8
point_spacing = 1.0
flux_correction = true      # beyond the paper: the same flux through every section

[pipe.constriction]
start = 20.0
half_length = 5.0
min_diameter = 9.6

[[cell]]
shape = "biconcave"
diameter = 11.0
center = [5.25, 15.5, 15.5]
subdivisions = 3
stretch_modulus = 4.56e-5
local_area_modulus = 4.56e-5
global_area_modulus = 4.56e-5
volume_modulus = 4.56e-5
bending_modulus = 4.56e-5   # beyond the paper: keeps the coarse mesh from folding at its poles

[similarity]
factor = 20.0

[run]
steps = 22000
output_every = 100
snapshot_every = 2000
checkpoint_every = 8000

[output]
directory = "out/default"
)";
}

Case builtin_case_with(const std::vector<std::string>& overrides) {
  return parse_case(builtin_case_text(), "built-in default", overrides);
}

// The ranges are checked by reading the case back from its table, so they are written once.
void validate(const Case& c) {
  check_cross_fields(read_case(to_table(c)));
}

// toml++ prints a double with 17 significant digits (6.7 as 6.7000000000000002); the shortest
// text that reads back exactly is friendlier in case.toml.
void write_value(std::ostream& os, const toml::node& n) {
  if (const auto* d = n.as_floating_point()) {
    os << format_double(d->get());
  } else if (const auto* a = n.as_array()) {
    os << '[';
    for (std::size_t k = 0; k < a->size(); ++k) {
      if (k) os << ", ";
      write_value(os, *a->get(k));
    }
    os << ']';
  } else {
    n.visit([&os](const auto& v) { os << v; });
  }
}

std::string to_toml(const Case& c) {
  const toml::table root = to_table(c);
  std::ostringstream os;
  // Section by section and key by key in the documented order (a toml::table is sorted).
  for (const SectionSpec& spec : section_specs()) {
    const auto write_keys = [&](const toml::table& section) {
      for (std::string_view key : spec.keys) {
        const toml::node* value = section.get(key);
        if (!value || value->is_table()) continue;  // optional keys; subsections below
        os << key << " = ";
        write_value(os, *value);
        os << '\n';
      }
    };
    if (const toml::array* cells = root.get_as<toml::array>(spec.name)) {  // [[cell]]
      for (const toml::node& cell : *cells) {
        os << "\n[[" << spec.name << "]]\n";
        write_keys(*cell.as_table());
      }
      continue;
    }
    const toml::table* section = root.get_as<toml::table>(spec.name);
    if (!section) continue;  // an optional section that is absent
    os << (os.tellp() > 0 ? "\n[" : "[") << spec.name << "]\n";
    write_keys(*section);
    if (const toml::table* sub = section->get_as<toml::table>("constriction")) {
      os << "\n[" << spec.name << ".constriction]\n";
      for (std::string_view key : constriction_keys) {
        os << key << " = ";
        write_value(os, *sub->get(key));
        os << '\n';
      }
    }
  }
  return os.str();
}

std::string_view to_string(geometry::PipeShape shape) {
  for (const auto& [name, value] : pipe_shape_names) {
    if (value == shape) return name;
  }
  return "?";
}

double filling_viscosity(const Case& c) {
  const bool outer = c.phase_field.initial != InitialPhase::inner;
  const bool inner = c.phase_field.initial != InitialPhase::outer;
  if (!inner) return c.fluid.viscosity_outer;
  if (!outer) return c.fluid.viscosity_inner;
  return std::min(c.fluid.viscosity_outer, c.fluid.viscosity_inner);
}

Case scaled(const Case& c) {
  Case out = c;
  const double s = c.similarity.factor;
  out.similarity.factor = 1.0;
  out.fluid.pressure_drop *= s;
  for (double& f : out.fluid.body_force)
    f *= s;
  for (CellSection& k : out.cells) {
    k.stretch_modulus *= s;
    k.local_area_modulus *= s;
    k.global_area_modulus *= s;
    k.volume_modulus *= s;
    k.bending_modulus *= s;
  }
  return out;
}

std::vector<membrane::Vec3> initial_vertices(const CellSection& cell) {
  return membrane::make_shape(membrane::octahedron_sphere(cell.subdivisions), cell.shape,
                              cell.diameter, {cell.center[0], cell.center[1], cell.center[2]},
                              {cell.axis[0], cell.axis[1], cell.axis[2]});
}

geometry::Pipe make_pipe(const Case& c) {
  geometry::Pipe p;
  if (!c.pipe) return p;
  p.shape = c.pipe->shape;
  p.size = c.pipe->diameter;
  p.cy = c.pipe->center[0];
  p.cz = c.pipe->center[1];
  p.period = c.lattice.nx;
  if (c.pipe->constriction) {
    const ConstrictionSection& k = *c.pipe->constriction;
    p.constriction = geometry::Constriction{k.start, k.half_length, k.min_diameter};
  }
  return p;
}

std::string_view to_string(BoxFace f) {
  for (const auto& [name, value] : box_face_names) {
    if (value == f) return name;
  }
  return "?";
}

std::string_view to_string(VertexVelocity v) {
  for (const auto& [name, value] : vertex_velocity_names) {
    if (value == v) return name;
  }
  return "?";
}

std::string_view to_string(InitialPhase p) {
  for (const auto& [name, value] : initial_phase_names) {
    if (value == p) return name;
  }
  return "?";
}

}  // namespace io
