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
      {"run", {"steps", "output_every", "snapshot_every", "threads"}},
      {"output", {"directory", "profiles"}},
  };
  return specs;
}

// Parts of the case file that exist in the documentation but come in a later release.
constexpr std::array<std::string_view, 2> later_sections = {"cell", "units"};
const std::vector<std::string_view> constriction_keys = {"start", "half_length", "min_diameter"};
constexpr std::string_view later_run_key = "checkpoint_every";

constexpr std::array<std::pair<std::string_view, BoxFace>, 2> box_face_names = {{
    {"wall", BoxFace::wall},
    {"periodic", BoxFace::periodic},
}};
constexpr std::array<std::pair<std::string_view, geometry::PipeShape>, 2> pipe_shape_names = {{
    {"circular", geometry::PipeShape::circular},
    {"square", geometry::PipeShape::square},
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
    const toml::table* section = node.as_table();
    if (!section) {
      fail(name, format_value(node), "must be a section [" + std::string(name) + "] (a table)");
    }
    for (const auto& [sub_key, sub_node] : *section) {
      const std::string dotted = std::string(name) + "." + std::string(sub_key.str());
      if (name == "run" && sub_key.str() == later_run_key) {
        fail(dotted, format_value(sub_node),
             "checkpoints and restart are not available in this version (they come in a later "
             "release)");
      }
      if (name == "pipe" && sub_key.str() == "constriction") {
        const toml::table* sub = sub_node.as_table();
        if (!sub) fail(dotted, format_value(sub_node), "must be a section [pipe.constriction]");
        for (const auto& [k, v] : *sub) {
          if (std::find(constriction_keys.begin(), constriction_keys.end(), k.str()) ==
              constriction_keys.end()) {
            throw InputError("unknown key '" + dotted + "." + std::string(k.str()) +
                             "' = " + format_value(v) +
                             "; allowed keys of [pipe.constriction]: " + join(constriction_keys));
          }
        }
        continue;
      }
      bool known = false;
      for (std::string_view k : spec->keys)
        known = known || k == sub_key.str();
      if (!known) {
        throw InputError("unknown key '" + dotted + "' = " + format_value(sub_node) +
                         "; allowed keys of [" + std::string(name) + "]: " + join(spec->keys));
      }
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

  const SectionReader run = section("run");
  c.run.steps = run.get_int("steps", c.run.steps, 1L);
  c.run.output_every = run.get_int("output_every", c.run.output_every, 1L);
  c.run.snapshot_every = run.get_int("snapshot_every", c.run.snapshot_every, 0L);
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
                          {"threads", std::int64_t{c.run.threads}}}},
      {"output", toml::table{{"directory", c.output.directory}, {"profiles", c.output.profiles}}},
  };
  if (c.pipe) root.insert("pipe", pipe_table(c));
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

  toml::table* table = &root;
  std::string prefix;
  for (std::size_t k = 0; k + 1 < path.size(); ++k) {
    prefix += (k ? "." : "") + path[k];
    toml::node* next = table->get(path[k]);
    if (!next) next = &table->insert(path[k], toml::table{}).first->second;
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
    const toml::table* section = root.get_as<toml::table>(spec.name);
    if (!section) continue;  // an optional section that is absent
    os << (os.tellp() > 0 ? "\n[" : "[") << spec.name << "]\n";
    for (std::string_view key : spec.keys) {
      const toml::node* value = section->get(key);
      if (!value || value->is_table()) continue;  // optional keys; subsections below
      os << key << " = ";
      write_value(os, *value);
      os << '\n';
    }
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

std::string_view to_string(InitialPhase p) {
  for (const auto& [name, value] : initial_phase_names) {
    if (value == p) return name;
  }
  return "?";
}

}  // namespace io
