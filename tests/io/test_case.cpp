#include "io/case.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <unistd.h>

#include "fluid/stability.hpp"

namespace {

// The message of the InputError that parse_case throws, or "" (and a test failure) if none.
std::string error_of(const std::string& toml_text, const std::vector<std::string>& overrides = {}) {
  try {
    (void)io::parse_case(toml_text, "test", overrides);
  } catch (const io::InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << toml_text;
  return "";
}

// A case in which every field differs from the default, with doubles that need all 17 digits.
io::Case unusual_case() {
  io::Case c;
  c.lattice = {7, 5, 4};
  c.fluid.viscosity_outer = 0.1;
  c.fluid.viscosity_inner = 1.0 / 3.0;
  c.fluid.viscosity_membrane = 5e-324;  // smallest denormal, still > 0
  c.fluid.pressure_drop = -1.7976931348623157e308;
  c.fluid.body_force = {1e-300, -0.0, 2.0 / 3.0};
  c.phase_field.a = 1.2345678901234567;
  c.phase_field.b = 7.0;
  c.phase_field.temperature = 0.01;
  c.phase_field.kappa = 0.0;
  c.phase_field.initial = io::InitialPhase::two_layer_z;
  c.boundary = {io::BoxFace::periodic, io::BoxFace::wall};
  c.run = {123456789012L, 7, 3, 5};
  c.output.directory = R"(out dir/it's "quoted" \ ünïcode)";
  c.output.profiles = false;
  c.coupling = {io::VertexVelocity::eq25, true};  // written without a cell, since not the default
  return c;
}

TEST(Case, DefaultsAreTheStructDefaultsAndValid) {
  const io::Case c = io::default_case();
  EXPECT_TRUE(c == io::Case{});
  EXPECT_EQ(c.lattice.nx, 16);
  EXPECT_EQ(c.boundary.y, io::BoxFace::wall);
  EXPECT_EQ(c.boundary.z, io::BoxFace::periodic);
  EXPECT_EQ(c.output.directory, "out/default");
  EXPECT_NO_THROW(io::validate(c));
  EXPECT_TRUE(io::parse_case("", "empty") == c);
  EXPECT_TRUE(io::default_case_with({}) == c);
}

TEST(Case, RoundTripOfTheDefaultCase) {
  const io::Case c = io::default_case();
  const std::string text = io::to_toml(c);
  EXPECT_TRUE(io::parse_case(text, "round trip") == c) << text;
}

TEST(Case, RoundTripIsExactForEveryField) {
  const io::Case c = unusual_case();
  ASSERT_NO_THROW(io::validate(c));
  const std::string text = io::to_toml(c);
  const io::Case back = io::parse_case(text, "round trip");
  EXPECT_TRUE(back == c) << text;
  EXPECT_TRUE(std::signbit(back.fluid.body_force[1]));
  EXPECT_EQ(io::to_toml(back), text);
}

// The viscosity that sets the flux correction's bulk viscosity (fluid/stability.hpp): the fluid
// that fills the pipe at the start, the plasma unless phase_field.initial puts the inner fluid
// there too; a cell's less viscous inside does not count. The paper's own 0.0393, which blew up
// in 2000 steps before the bulk viscosity, is accepted with the flux correction.
TEST(Case, FillingViscosityIsTheFluidAtTheStart) {
  const std::string pipe =
      "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.4\nflux_correction = true\n"
      "[fluid]\nviscosity_outer = 0.1\nviscosity_inner = 0.05\n";
  EXPECT_EQ(io::filling_viscosity(io::parse_case(pipe, "outer")), 0.1);
  EXPECT_EQ(io::filling_viscosity(
                io::parse_case(pipe + "[phase_field]\ninitial = \"two_layer_y\"\n", "layers")),
            0.05);
  EXPECT_EQ(
      io::filling_viscosity(io::parse_case(pipe + "[phase_field]\ninitial = \"inner\"\n", "inner")),
      0.05);
  EXPECT_NO_THROW(io::parse_case(
      "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.4\nflux_correction = true\n"
      "[fluid]\nviscosity_outer = 0.0393\n",
      "the paper's viscosity"));
}

TEST(Case, RoundTripOfPipes) {
  for (const char* text :
       {"[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.4\n",
        "[lattice]\nnx = 105\nny = 56\nnz = 56\n[fluid]\nviscosity_outer = 0.1\n"
        "[pipe]\nshape = \"square\"\ndiameter = 49.6\n"
        "center = [28.0, 27.5]\npoints_per_ring = 160\nforcing_iterations = 12\n"
        "flux_correction = true\n"
        "[pipe.constriction]\nstart = 40.0\nhalf_length = 10.0\nmin_diameter = 19.2\n"}) {
    const io::Case c = io::parse_case(text, "pipe");
    ASSERT_TRUE(c.pipe.has_value());
    const std::string out = io::to_toml(c);
    EXPECT_TRUE(io::parse_case(out, "round trip") == c) << out;
  }
  const io::Case straight =
      io::parse_case("[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.4\n", "p");
  EXPECT_EQ(straight.pipe->center[0], 14.5);     // the box centre, filled in
  EXPECT_EQ(straight.pipe->point_spacing, 1.0);  // the default spacing
  EXPECT_EQ(straight.pipe->forcing_iterations, 6);
  EXPECT_FALSE(straight.pipe->flux_correction);  // the paper's method
  EXPECT_FALSE(straight.pipe->constriction.has_value());
  EXPECT_FALSE(io::default_case().pipe.has_value());
}

TEST(Case, CellsRoundTripAndTakeOverrides) {
  const std::string text =
      "[lattice]\nnx = 105\nny = 56\nnz = 56\n[boundary]\nz = \"wall\"\n[pipe]\n"
      "diameter = 49.6\n[[cell]]\ncenter = [10.5, 27.5, 27.5]\n[[cell]]\nshape = \"sphere\"\n"
      "diameter = 10.0\ncenter = [60.0, 27.5, 27.5]\nsubdivisions = 2\nbending_modulus = 1e-5\n"
      "[similarity]\nfactor = 40.0\n[run]\ncheckpoint_every = 500\n";
  const io::Case c = io::parse_case(text, "cells");
  ASSERT_EQ(c.cells.size(), 2u);
  EXPECT_EQ(c.cells[0].shape, membrane::Shape::biconcave);  // the defaults of interface.md
  EXPECT_EQ(c.cells[0].diameter, 22.0);
  EXPECT_EQ(c.cells[0].subdivisions, 3);
  EXPECT_EQ(c.cells[0].stretch_modulus, 2.28e-5);
  EXPECT_EQ(c.cells[1].bending_modulus, 1e-5);
  EXPECT_EQ(c.similarity.factor, 40.0);
  EXPECT_EQ(c.run.checkpoint_every, 500);
  const std::string out = io::to_toml(c);
  EXPECT_NE(out.find("[[cell]]"), std::string::npos) << out;
  EXPECT_TRUE(io::parse_case(out, "round trip") == c) << out;
  // --set reaches a cell by its index, as cell.1.key or cell[1].key.
  const io::Case o =
      io::parse_case(text, "cells", {"cell.1.diameter=12.0", "cell[0].volume_modulus=1e-4"});
  EXPECT_EQ(o.cells[1].diameter, 12.0);
  EXPECT_EQ(o.cells[0].volume_modulus, 1e-4);
  // The similarity factor scales the drive and the moduli, nothing else.
  const io::Case s = io::scaled(c);
  EXPECT_EQ(s.similarity.factor, 1.0);
  EXPECT_DOUBLE_EQ(s.fluid.pressure_drop, 40.0 * c.fluid.pressure_drop);
  EXPECT_DOUBLE_EQ(s.cells[0].stretch_modulus, 40.0 * 2.28e-5);
  EXPECT_DOUBLE_EQ(s.cells[1].bending_modulus, 40.0 * 1e-5);
  EXPECT_EQ(s.fluid.viscosity_outer, c.fluid.viscosity_outer);
}

TEST(Case, RoundTripOfDoublesIsExact) {
  for (double v : {0.1, 0.1 + 0.2, 1.0 / 3.0, 5e-324, 2.2250738585072014e-308, 1e-300,
                   1.7976931348623157e308, -0.0, 1e22, 123456789.12345679, 4.35, 1e-5, 5.5e-6, -7.0,
                   1.0 + std::numeric_limits<double>::epsilon()}) {
    io::Case c;
    c.fluid.pressure_drop = v;
    const io::Case back = io::parse_case(io::to_toml(c), "doubles");
    EXPECT_EQ(back.fluid.pressure_drop, v) << io::to_toml(c);
    EXPECT_EQ(std::signbit(back.fluid.pressure_drop), std::signbit(v));
  }
}

TEST(Case, RoundTripOfEveryEnumValue) {
  for (auto initial : {io::InitialPhase::outer, io::InitialPhase::inner,
                       io::InitialPhase::two_layer_y, io::InitialPhase::two_layer_z}) {
    for (auto face : {io::BoxFace::wall, io::BoxFace::periodic}) {
      io::Case c;
      c.phase_field.initial = initial;
      c.boundary = {face, face};
      EXPECT_TRUE(io::parse_case(io::to_toml(c), "enums") == c) << io::to_toml(c);
    }
  }
}

TEST(Case, ToTomlWritesEverySectionAndKey) {
  const std::string text = io::to_toml(io::default_case());
  for (const char* part : {"[lattice]",
                           "nx = ",
                           "ny = ",
                           "nz = ",
                           "[fluid]",
                           "viscosity_outer = ",
                           "viscosity_inner = ",
                           "viscosity_membrane = ",
                           "pressure_drop = ",
                           "body_force = ",
                           "[phase_field]",
                           "a = ",
                           "b = ",
                           "temperature = ",
                           "kappa = ",
                           "initial = ",
                           "[boundary]",
                           "y = ",
                           "z = ",
                           "[run]",
                           "steps = ",
                           "output_every = ",
                           "snapshot_every = ",
                           "threads = ",
                           "[output]",
                           "directory = ",
                           "profiles = true"}) {
    EXPECT_NE(text.find(part), std::string::npos) << part << " missing in\n" << text;
  }
  EXPECT_NE(text.find("\nb = 6.7\n"), std::string::npos) << text;  // shortest exact doubles
  EXPECT_NE(text.find("\nbody_force = [0.0, 0.0, 0.0]\n"), std::string::npos) << text;
  EXPECT_LT(text.find("[lattice]"), text.find("[fluid]"));  // the documented order
  EXPECT_LT(text.find("[run]"), text.find("[output]"));
}

TEST(Case, ParsesTheDocumentedKeys) {
  const io::Case c = io::parse_case(R"(
[lattice]
nx = 105
ny = 56
nz = 56
[fluid]
viscosity_outer = 3.93e-2
pressure_drop = 5.5e-6
body_force = [1e-7, 0.0, -2e-7]
[phase_field]
initial = "two_layer_y"
[boundary]
y = "wall"
z = "wall"
[run]
steps = 20000
snapshot_every = 5000
threads = 4
[output]
directory = "out/case-name"
profiles = false
)",
                                    "documented");
  EXPECT_EQ(c.lattice.nx, 105);
  EXPECT_EQ(c.lattice.nz, 56);
  EXPECT_EQ(c.fluid.viscosity_outer, 3.93e-2);
  EXPECT_EQ(c.fluid.viscosity_inner, io::FluidSection{}.viscosity_inner);  // default kept
  EXPECT_EQ(c.fluid.pressure_drop, 5.5e-6);
  EXPECT_EQ(c.fluid.body_force[2], -2e-7);
  EXPECT_EQ(c.phase_field.initial, io::InitialPhase::two_layer_y);
  EXPECT_EQ(c.boundary.z, io::BoxFace::wall);
  EXPECT_EQ(c.run.steps, 20000);
  EXPECT_EQ(c.run.snapshot_every, 5000);
  EXPECT_EQ(c.run.threads, 4);
  EXPECT_EQ(c.output.directory, "out/case-name");
  EXPECT_FALSE(c.output.profiles);
}

TEST(Case, IntegersAreAcceptedForFloats) {
  const io::Case c = io::parse_case(
      "[fluid]\npressure_drop = -2\nbody_force = [0, 1, 0]\n[phase_field]\na = 1\nb = 7\nkappa = "
      "0\n",
      "ints");
  EXPECT_EQ(c.fluid.pressure_drop, -2.0);
  EXPECT_EQ(c.fluid.body_force[1], 1.0);
  EXPECT_EQ(c.phase_field.a, 1.0);
  EXPECT_EQ(c.phase_field.b, 7.0);
  EXPECT_EQ(c.phase_field.kappa, 0.0);
}

TEST(Case, ViscosityAtTheStabilityBoundIsAccepted) {
  const io::Case c = io::default_case_with(
      {"fluid.viscosity_outer=" + std::to_string(fluid::max_stable_viscosity)});
  EXPECT_LE(c.fluid.viscosity_outer, fluid::max_stable_viscosity);
}

TEST(Case, OverridesAreApplied) {
  const io::Case c = io::parse_case(
      "[fluid]\npressure_drop = 1.0\n[lattice]\nnx = 10\n", "ovr",
      {"fluid.pressure_drop=1e-5", "boundary.y=periodic", "lattice.nx = 64", "lattice.nx=65",
       "run.steps=10", "output.directory=out/run 1", "output.profiles=false",
       "fluid.body_force=[1e-6, 0, 0]", "phase_field.initial=\"inner\""});
  EXPECT_EQ(c.fluid.pressure_drop, 1e-5);          // overrides the file
  EXPECT_EQ(c.boundary.y, io::BoxFace::periodic);  // a plain string, no quotes needed
  EXPECT_EQ(c.lattice.nx, 65);                     // the last one wins
  EXPECT_EQ(c.run.steps, 10);                      // creates the section
  EXPECT_EQ(c.output.directory, "out/run 1");
  EXPECT_FALSE(c.output.profiles);
  EXPECT_EQ(c.fluid.body_force[0], 1e-6);
  EXPECT_EQ(c.phase_field.initial, io::InitialPhase::inner);
}

TEST(Case, OverrideValueMayContainEquals) {
  const io::Case c = io::default_case_with({"output.directory=\"a=b\""});
  EXPECT_EQ(c.output.directory, "a=b");
}

TEST(Case, DefaultCaseWithOverrides) {
  const io::Case c = io::default_case_with({"lattice.ny=20", "run.threads=2"});
  io::Case expected = io::default_case();
  expected.lattice.ny = 20;
  expected.run.threads = 2;
  EXPECT_TRUE(c == expected);
}

TEST(Case, EnumNames) {
  EXPECT_EQ(io::to_string(io::BoxFace::wall), "wall");
  EXPECT_EQ(io::to_string(io::BoxFace::periodic), "periodic");
  EXPECT_EQ(io::to_string(io::InitialPhase::outer), "outer");
  EXPECT_EQ(io::to_string(io::InitialPhase::inner), "inner");
  EXPECT_EQ(io::to_string(io::InitialPhase::two_layer_y), "two_layer_y");
  EXPECT_EQ(io::to_string(io::InitialPhase::two_layer_z), "two_layer_z");
}

TEST(Case, ValidateChecksRangesOfAStruct) {
  io::Case c;
  c.run.steps = 0;
  try {
    io::validate(c);
    FAIL() << "no InputError";
  } catch (const io::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("run.steps"), std::string::npos) << e.what();
  }
  c = io::Case{};
  c.fluid.body_force[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(io::validate(c), io::InputError);
  c = io::Case{};
  c.output.directory = "two\nlines";  // would not survive to_toml
  EXPECT_THROW(io::validate(c), io::InputError);
  c = io::Case{};
  c.lattice.nz = 1;
  c.boundary.z = io::BoxFace::wall;
  EXPECT_THROW(io::validate(c), io::InputError);
}

TEST(Case, LoadCase) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("rbcflow_test_case_" + std::to_string(::getpid()) + ".toml");
  {
    std::ofstream out(path);
    out << "[lattice]\nnx = 12\n";
  }
  EXPECT_EQ(io::load_case(path.string()).lattice.nx, 12);
  EXPECT_EQ(io::load_case(path.string(), {"lattice.nx=13"}).lattice.nx, 13);
  {
    std::ofstream out(path);
    out << "[lattice]\nnx = 0\n";
  }
  try {
    (void)io::load_case(path.string());
    ADD_FAILURE() << "no InputError";
  } catch (const io::InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("case " + path.string() + ": ", 0), 0u) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(Case, LoadCaseOfAMissingFile) {
  try {
    (void)io::load_case("/nonexistent/dir/case.toml");
    FAIL() << "no InputError";
  } catch (const io::InputError& e) {
    EXPECT_STREQ(e.what(), "case file '/nonexistent/dir/case.toml': cannot be read");
  }
  EXPECT_THROW((void)io::load_case(std::filesystem::temp_directory_path().string()),
               io::InputError);
}

TEST(Case, MessageFormat) {
  const std::string head = "case test: key 'fluid.viscosity_outer' = -0.1: must be > 0 and <= ";
  const std::string tail = " (stability bound of the explicit viscous term)";
  const std::string message = error_of("[fluid]\nviscosity_outer = -0.1\n");
  ASSERT_EQ(message.rfind(head, 0), 0u) << message;
  ASSERT_GT(message.size(), head.size() + tail.size()) << message;
  ASSERT_EQ(message.substr(message.size() - tail.size()), tail) << message;
  const std::string bound = message.substr(head.size(), message.size() - head.size() - tail.size());
  EXPECT_EQ(std::stod(bound), fluid::max_stable_viscosity) << message;  // exact, not rounded

  EXPECT_EQ(
      error_of("[lattice]\nnx = = 3\n").rfind("case test: TOML syntax error at line 2, column ", 0),
      0u);
}

// ---------------------------------------------------------------------------------------------
// Bad inputs: each must throw InputError with one line naming the key (or section), the value
// and what is allowed.

struct BadInput {
  const char* label;
  std::string toml;
  std::vector<std::string> overrides;
  std::vector<std::string> must_contain;
};

void PrintTo(const BadInput& b, std::ostream* os) {
  *os << b.label;
}

class CaseBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(CaseBadInput, IsRejectedWithOneClearLine) {
  const BadInput& bad = GetParam();
  std::string message;
  try {
    (void)io::parse_case(bad.toml, "test", bad.overrides);
    FAIL() << "no InputError";
  } catch (const io::InputError& e) {
    message = e.what();
  }
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  for (const std::string& part : bad.must_contain) {
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' missing in: " << message;
  }
}

const std::vector<BadInput> bad_inputs = {
    {"unknown_key",
     "[fluid]\nviscosity = 0.25\n",
     {},
     {"case test: ", "'fluid.viscosity'", "0.25", "viscosity_outer, viscosity_inner"}},
    {"coupling_volume_correction_not_a_bool",
     "[coupling]\nvolume_correction = \"yes\"\n",
     {},
     {"'coupling.volume_correction'", "\"yes\"", "true or false"}},
    {"unknown_section", "[solver]\ntau = 1.0\n", {}, {"solver", "lattice, fluid"}},
    {"unknown_top_level_key", "nx = 32\n", {}, {"'nx'", "32", "lattice"}},
    {"section_not_a_table", "lattice = 3\n", {}, {"'lattice' = 3", "section"}},
    {"pipe_no_diameter", "[pipe]\nshape = \"circular\"\n", {}, {"'pipe.diameter' is missing"}},
    {"pipe_shape",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\nshape = \"oval\"\ndiameter = 20.0\n",
     {},
     {"'pipe.shape' = \"oval\"", "\"circular\", \"square\""}},
    {"pipe_diameter_negative",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = -2.0\n",
     {},
     {"'pipe.diameter' = -2.0", "> 0"}},
    {"pipe_too_big",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 26.0\n",
     {},
     {"'pipe.diameter' = 26.0", "must fit in the box"}},
    {"pipe_off_centre",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\ncenter = [10.0, 14.5]\n",
     {},
     {"'pipe.diameter' = 20.0", "along y"}},
    {"pipe_center_one",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\ncenter = [10.0]\n",
     {},
     {"'pipe.center' = [10.0]", "2 finite numbers"}},
    {"pipe_both_spacings",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\npoints_per_ring = "
     "60\npoint_spacing = 1.0\n",
     {},
     {"pipe.points_per_ring", "pipe.point_spacing", "exactly one"}},
    {"pipe_spacing_leaks",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\npoint_spacing = 1.6\n",
     {},
     {"'pipe.point_spacing' = 1.6", "<= 1.5", "leaks"}},
    {"pipe_too_few_points",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\npoints_per_ring = 20\n",
     {},
     {"'pipe.points_per_ring' = 20", "3.142", "at least 42"}},
    {"pipe_forcing_negative",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\nforcing_iterations = -1\n",
     {},
     {"'pipe.forcing_iterations' = -1"}},
    {"pipe_flux_correction_not_bool",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\nflux_correction = 1\n",
     {},
     {"'pipe.flux_correction' = 1", "true or false"}},
    {"pipe_unknown_key",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\nradius = 10.0\n",
     {},
     {"'pipe.radius'", "shape, diameter"}},
    {"constriction_outside",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\n[pipe.constriction]\nstart = "
     "30.0\nhalf_length = 10.0\nmin_diameter = 10.0\n",
     {},
     {"'pipe.constriction.half_length' = 10.0", "inside the box"}},
    {"constriction_wider",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\n[pipe.constriction]\nstart = "
     "10.0\nhalf_length = 10.0\nmin_diameter = 22.0\n",
     {},
     {"'pipe.constriction.min_diameter' = 22.0", "<= pipe.diameter"}},
    {"constriction_missing_key",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\n[pipe.constriction]\nstart = "
     "10.0\n",
     {},
     {"'pipe.constriction.half_length' is missing"}},
    {"constriction_unknown_key",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\n[pipe.constriction]\nlength = "
     "10.0\n",
     {},
     {"'pipe.constriction.length'", "start, half_length, min_diameter"}},
    {"constriction_zero_length",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[pipe]\ndiameter = 20.0\n[pipe.constriction]\nstart = "
     "10.0\nhalf_length = 0.0\nmin_diameter = 10.0\n",
     {},
     {"'pipe.constriction.half_length' = 0.0", "> 0"}},
    {"cell_missing_center",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\nshape = \"sphere\"\n",
     {},
     {"'cell[0].center' is missing"}},
    {"cell_bad_shape",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\nshape = \"cube\"\ncenter = [30, 19.5, 19.5]\n",
     {},
     {"'cell[0].shape' = \"cube\"", "\"biconcave\", \"sphere\""}},
    {"cell_subdivisions",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [30, 19.5, 19.5]\nsubdivisions = 7\n",
     {},
     {"'cell[0].subdivisions' = 7", "from 0 to 6"}},
    {"cell_modulus",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [30, 19.5, 19.5]\nvolume_modulus = -1.0\n",
     {},
     {"'cell[0].volume_modulus' = -1.0", "> 0"}},
    {"cell_axis_zero",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [30, 19.5, 19.5]\naxis = [0, 0, 0]\n",
     {},
     {"'cell[0].axis'", "non-zero"}},
    {"cell_near_pipe_wall",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [30, 19.5, 19.5]\ndiameter = 27.0\nshape = \"sphere\"\n",
     {},
     {"'cell[0].center' = [30.0, 19.5, 19.5]", "from the pipe wall", "2 lattice units"}},
    {"cell_near_box_wall",
     "[lattice]\nnx = 40\nny = 20\nnz = 8\n[[cell]]\nshape = \"sphere\"\ndiameter = 8.0\n"
     "center = [20, 3.0, 4.0]\n",
     {},
     {"'cell[0].center'", "box wall normal to y"}},
    {"cell_longer_than_box",
     "[lattice]\nnx = 10\nny = 30\nnz = 30\n[boundary]\nz = \"wall\"\n[[cell]]\n"
     "shape = \"sphere\"\ndiameter = 12.0\ncenter = [5, 14.5, 14.5]\n",
     {},
     {"'cell[0].diameter' = 12.0", "shorter than nx - 2"}},
    {"cells_overlap",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [30, 19.5, 19.5]\ndiameter = 12.0\n[[cell]]\n"
     "center = [31, 19.5, 19.5]\ndiameter = 12.0\n",
     {},
     {"'cell[1].center' = [31.0, 19.5, 19.5]", "overlaps cell[0]"}},
    {"cells_overlap_across_periodic_x",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [2, 19.5, 19.5]\ndiameter = 12.0\n[[cell]]\n"
     "center = [58, 19.5, 19.5]\ndiameter = 12.0\n",
     {},
     {"'cell[1].center'", "overlaps cell[0]"}},
    {"cell_unknown_key",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [30, 19.5, 19.5]\nradius = 3.0\n",
     {},
     {"'cell[0].radius' = 3.0", "allowed keys of [cell[0]]: shape, diameter"}},
    {"cell_not_sections", "cell = 3\n", {}, {"'cell' = 3", "[[cell]]"}},
    {"cell_too_small",
     "[[cell]]\ncenter = [8, 12, 2]\ndiameter = 1.0\n",
     {},
     {"'cell[0].diameter' = 1.0", ">= 2"}},
    {"cell_wider_than_periodic_z",
     "[lattice]\nnx = 40\nny = 30\nnz = 8\n[[cell]]\nshape = \"sphere\"\ndiameter = 8.0\n"
     "center = [20, 14.5, 3.5]\n",
     {},
     {"'cell[0].diameter' = 8.0", "periodic y or z"}},
    {"override_cell_without_index",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[[cell]]\nshape = \"sphere\"\ndiameter = 8.0\n"
     "center = [20, 14.5, 14.5]\n",
     {"cell.diameter=12"},
     {"option --set 'cell.diameter=12'", "name one by its index, such as cell.0.diameter"}},
    {"similarity_zero", "[similarity]\nfactor = 0\n", {}, {"'similarity.factor' = 0", "> 0"}},
    {"units_unknown_key", "[units]\nlength = 1.0\n", {}, {"units.length", "cell_diameter_um"}},
    {"units_incomplete",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[[cell]]\nshape = \"sphere\"\ndiameter = 8.0\n"
     "center = [20, 14.5, 14.5]\n[units]\ncell_diameter_um = 8.0\n",
     {},
     {"units.plasma_viscosity_pa_s", "missing"}},
    {"units_negative_viscosity",
     "[lattice]\nnx = 40\nny = 30\nnz = 30\n[[cell]]\nshape = \"sphere\"\ndiameter = 8.0\n"
     "center = [20, 14.5, 14.5]\n[units]\ncell_diameter_um = 8.0\nplasma_viscosity_pa_s = -1e-3\n"
     "density_kg_m3 = 1025.0\n",
     {},
     {"'units.plasma_viscosity_pa_s' = -0.001", "> 0"}},
    {"units_without_cell",
     "[units]\ncell_diameter_um = 8.0\nplasma_viscosity_pa_s = 1.2e-3\ndensity_kg_m3 = 1025.0\n",
     {},
     {"units.cell_diameter_um", "needs a [[cell]]"}},
    {"checkpoint_negative",
     "[run]\ncheckpoint_every = -1\n",
     {},
     {"'run.checkpoint_every' = -1", "integer >= 0"}},
    {"nx_zero", "[lattice]\nnx = 0\n", {}, {"'lattice.nx' = 0", "integer >= 1"}},
    {"nx_float", "[lattice]\nnx = 32.5\n", {}, {"'lattice.nx' = 32.5", "integer >= 1"}},
    {"nx_float_whole", "[lattice]\nny = 32.0\n", {}, {"'lattice.ny' = 32.0", "integer"}},
    {"nx_string", "[lattice]\nnx = \"32\"\n", {}, {"'lattice.nx' = \"32\"", "integer"}},
    {"nx_too_big", "[lattice]\nnz = 3000000000\n", {}, {"'lattice.nz' = 3000000000", "<="}},
    {"viscosity_negative",
     "[fluid]\nviscosity_outer = -0.1\n",
     {},
     {"'fluid.viscosity_outer' = -0.1", "> 0 and <= ", "stability bound"}},
    {"viscosity_zero",
     "[fluid]\nviscosity_membrane = 0\n",
     {},
     {"'fluid.viscosity_membrane' = 0", "> 0"}},
    {"viscosity_above_bound",
     "[fluid]\nviscosity_inner = 100.0\n",
     {},
     {"'fluid.viscosity_inner' = 100.0", "stability bound of the explicit viscous term"}},
    {"viscosity_string",
     "[fluid]\nviscosity_outer = \"0.1\"\n",
     {},
     {"'fluid.viscosity_outer' = \"0.1\"", "number"}},
    {"pressure_drop_inf",
     "[fluid]\npressure_drop = inf\n",
     {},
     {"'fluid.pressure_drop' = inf", "finite number"}},
    {"pressure_drop_nan",
     "[fluid]\npressure_drop = nan\n",
     {},
     {"'fluid.pressure_drop' = nan", "finite number"}},
    {"body_force_two",
     "[fluid]\nbody_force = [1.0, 2.0]\n",
     {},
     {"'fluid.body_force' = [1.0, 2.0]", "array of 3 finite numbers"}},
    {"body_force_string",
     "[fluid]\nbody_force = [0.0, \"x\", 0.0]\n",
     {},
     {"'fluid.body_force' = [0.0, \"x\", 0.0]", "array of 3"}},
    {"body_force_scalar", "[fluid]\nbody_force = 1e-5\n", {}, {"'fluid.body_force' = 1e-5"}},
    {"boundary_open",
     "[boundary]\ny = \"open\"\n",
     {},
     {"'boundary.y' = \"open\"", "\"wall\", \"periodic\""}},
    {"boundary_bool", "[boundary]\nz = true\n", {}, {"'boundary.z' = true", "\"wall\""}},
    {"initial_foo",
     "[phase_field]\ninitial = \"foo\"\n",
     {},
     {"'phase_field.initial' = \"foo\"", "\"outer\", \"inner\", \"two_layer_y\", \"two_layer_z\""}},
    {"a_zero", "[phase_field]\na = 0\n", {}, {"'phase_field.a' = 0", "> 0"}},
    {"b_negative", "[phase_field]\nb = -6.7\n", {}, {"'phase_field.b' = -6.7", "> 0"}},
    {"kappa_negative", "[phase_field]\nkappa = -0.5\n", {}, {"'phase_field.kappa' = -0.5", ">= 0"}},
    {"temperature_zero",
     "[phase_field]\ntemperature = 0.0\n",
     {},
     {"'phase_field.temperature' = 0.0", "> 0"}},
    {"temperature_no_coexistence",
     "[phase_field]\ntemperature = 0.1\n",
     {},
     {"case test: ", "'phase_field.temperature' = 0.1", "coexisting", "0.04422"}},
    {"steps_zero", "[run]\nsteps = 0\n", {}, {"'run.steps' = 0", ">= 1"}},
    {"output_every_zero", "[run]\noutput_every = 0\n", {}, {"'run.output_every' = 0", ">= 1"}},
    {"snapshot_every_negative",
     "[run]\nsnapshot_every = -5\n",
     {},
     {"'run.snapshot_every' = -5", ">= 0"}},
    {"threads_negative", "[run]\nthreads = -1\n", {}, {"'run.threads' = -1", ">= 0"}},
    {"profiles_int", "[output]\nprofiles = 1\n", {}, {"'output.profiles' = 1", "true or false"}},
    {"profiles_string",
     "[output]\nprofiles = \"yes\"\n",
     {},
     {"'output.profiles' = \"yes\"", "true or false"}},
    {"directory_empty",
     "[output]\ndirectory = \"\"\n",
     {},
     {"'output.directory' = \"\"", "non-empty string"}},
    {"directory_newline",
     "[output]\ndirectory = \"a\\nb\"\n",
     {},
     {"'output.directory' = \"a\\nb\"", "control characters"}},
    {"ny_one_with_wall",
     "[lattice]\nny = 1\n[boundary]\ny = \"wall\"\n",
     {},
     {"'lattice.ny' = 1", ">= 2", "boundary.y = \"wall\""}},
    {"nz_one_with_wall",
     "[lattice]\nnz = 1\n[boundary]\nz = \"wall\"\n",
     {},
     {"'lattice.nz' = 1", "boundary.z = \"wall\""}},
    {"two_layer_y_small",
     "[lattice]\nny = 3\n[phase_field]\ninitial = \"two_layer_y\"\n",
     {},
     {"'lattice.ny' = 3", ">= 4", "two_layer_y"}},
    {"two_layer_z_small",
     "[lattice]\nnz = 3\n[phase_field]\ninitial = \"two_layer_z\"\n",
     {},
     {"'lattice.nz' = 3", ">= 4", "two_layer_z"}},
    {"override_no_equals",
     "",
     {"xyz"},
     {"option --set 'xyz': expected KEY=VALUE with a dotted key such as fluid.pressure_drop=1e-5"}},
    {"override_empty_key", "", {"=3"}, {"option --set '=3'", "KEY=VALUE"}},
    {"override_undotted_key", "", {"steps=3"}, {"option --set 'steps=3'", "dotted key"}},
    {"override_empty_part", "", {"run..steps=3"}, {"option --set 'run..steps=3'", "KEY=VALUE"}},
    {"override_into_value",
     "[fluid]\npressure_drop = 1.0\n",
     {"fluid.pressure_drop.x=1"},
     {"option --set 'fluid.pressure_drop.x=1'", "'fluid.pressure_drop'", "not a section"}},
    {"override_into_default",
     "",
     {"fluid.pressure_drop.x=1"},
     {"'fluid.pressure_drop' = { x = 1 }", "finite number"}},
    {"override_unknown_key", "", {"fluid.foo=1"}, {"'fluid.foo' = 1", "allowed keys of [fluid]"}},
    {"override_unknown_section", "", {"solver.tau=1"}, {"solver", "allowed sections"}},
    {"override_bad_value", "", {"boundary.z=open"}, {"'boundary.z' = \"open\"", "\"wall\""}},
    {"override_float_for_int", "", {"run.steps=1e3"}, {"'run.steps' = 1000.0", "integer"}},
    {"override_cell_index",
     "[lattice]\nnx = 60\nny = 40\nnz = 40\n[boundary]\nz = \"wall\"\n[pipe]\ndiameter = "
     "30.0\n[[cell]]\ncenter = [30, 19.5, 19.5]\n",
     {"cell.1.diameter=10"},
     {"option --set 'cell.1.diameter=10'", "'cell' holds 1 section(s)"}},
    {"syntax_error", "[lattice]\nnx = \n", {}, {"case test: TOML syntax error at line 2, column "}},
    {"syntax_duplicate_key",
     "[lattice]\nnx = 3\nnx = 4\n",
     {},
     {"case test: TOML syntax error at line 3"}},
};

INSTANTIATE_TEST_SUITE_P(Case, CaseBadInput, ::testing::ValuesIn(bad_inputs),
                         [](const ::testing::TestParamInfo<BadInput>& p) {
                           return std::string(p.param.label);
                         });

}  // namespace
