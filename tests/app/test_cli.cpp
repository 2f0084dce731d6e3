// The command line as users and scripts see it: exit codes, one-line errors, the output folder.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <regex>
#include <sstream>

#include "app/cli.hpp"
#include "app/simulation.hpp"
#include "app/sweep.hpp"
#include "cli_run.hpp"
#include "fluid/analytic.hpp"
#include "geometry/pipe.hpp"
#include "io/case.hpp"
#include "io/files.hpp"

namespace fs = std::filesystem;

using cli_test::cli;
using cli_test::lines;
using cli_test::Result;
using cli_test::scratch;

namespace {

fs::path write_case(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("rbcflow_case_" + name + ".toml");
  std::ofstream(p) << text;
  return p;
}

const char* tiny = R"(
[lattice]
nx = 4
ny = 10
nz = 3
[fluid]
viscosity_outer = 0.1
pressure_drop = 4e-5
[run]
steps = 40
output_every = 10
snapshot_every = 20
)";

}  // namespace

TEST(Cli, VersionAndHelp) {
  const Result v = cli({"--version"});
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.out.find("rbcflow 0."), std::string::npos);
  EXPECT_EQ(cli({"--help"}).code, 0);
  EXPECT_EQ(cli({"run", "--help"}).code, 0);
}

// Each bad option: exit 2, one line on stderr that names the option or key.
struct BadInput {
  std::vector<std::string> args;
  std::string names;
};

class CliBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(CliBadInput, ExitsWithCode2AndOneLineNamingIt) {
  const Result r = cli(GetParam().args);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find(GetParam().names), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Options, CliBadInput,
    ::testing::Values(
        BadInput{{}, "subcommand"}, BadInput{{"frobnicate"}, "frobnicate"},
        BadInput{{"run", "--bogus"}, "--bogus"},
        BadInput{{"run", "--steps", "0"}, "--steps: '0': allowed is an integer >= 1"},
        BadInput{{"run", "--steps", "many"}, "--steps"},
        BadInput{{"run", "--threads", "-2"}, "--threads: '-2': allowed is an integer >= 0"},
        BadInput{{"bench", "--steps", "0"}, "--steps: '0': allowed is an integer >= 1"},
        BadInput{{"sweep", RBCFLOW_SOURCE_DIR "/cases/channel.toml", "--param",
                  "fluid.pressure_drop=1e-5", "--jobs", "0"},
                 "--jobs: '0': allowed is an integer >= 1"},
        BadInput{{"run", "/nonexistent/case.toml"}, "/nonexistent/case.toml"},
        BadInput{{"check", "--bogus"}, "--bogus"}, BadInput{{"run", "--set", "novalue"}, "novalue"},
        BadInput{{"run", "--set", "fluid.viscosity_outer=-1"}, "fluid.viscosity_outer"},
        BadInput{{"run", "--set", "fluid.viscosity_inner=2"}, "fluid.viscosity_inner"},
        BadInput{{"run", "--set", "pipe.diameter=40"}, "pipe.diameter"},
        BadInput{{"run", "--set", "cell.0.center=[20.0, 4.0, 15.5]"}, "cell[0].center"},
        BadInput{{"run", "--restart", "/nonexistent/checkpoint.bin"}, "--restart"},
        BadInput{{"run", "--set", "lattice.ny=abc"}, "lattice.ny"},
        BadInput{{"run", "--set", "boundary.z=open"}, "boundary.z"},
        BadInput{{"check", "--set", "run.output_every=0", RBCFLOW_SOURCE_DIR "/cases/channel.toml"},
                 "run.output_every"},
        BadInput{{"check", RBCFLOW_SOURCE_DIR "/tests/app/bad-unknown-key.toml"}, "lattice.nxx"}));

TEST(Cli, NothingIsWrittenBeforeTheCaseIsValid) {
  const fs::path out = scratch("invalid");
  const Result r = cli({"run", "--out", out.string(), "--set", "lattice.nx=0"});
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(fs::exists(out));
  const fs::path bad = write_case("cell", "[[cell]]\nshape = \"sphere\"\n");
  EXPECT_EQ(cli({"run", bad.string(), "--out", out.string()}).code, 2);
  EXPECT_FALSE(fs::exists(out));
}

TEST(Cli, CheckPrintsTheDerivedNumbers) {
  const Result r = cli({"check", RBCFLOW_SOURCE_DIR "/cases/channel.toml"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("phi_min = 0.011337"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("phi_max = 0.097137"), std::string::npos);
  EXPECT_NE(r.out.find("U_max = "), std::string::npos);
  EXPECT_NE(r.out.find("nodes"), std::string::npos);
  EXPECT_NE(r.out.find("MiB"), std::string::npos);
  EXPECT_NE(r.out.find("steps"), std::string::npos);
}

// The passage line of a constricted case: Q from lubrication theory and Sampson's entrance
// (fluid::constriction_flow_rate, tested in tests/fluid), the wide section's Poiseuille
// centreline for that Q (u_max / mean = 2 in a circle, 2.0963 in a square: Shah & London 1978),
// and the steps to one D0 past the constriction at that speed.
TEST(Cli, CheckEstimatesTheCellsPassageThroughTheConstriction) {
  for (const char* shape : {"circular", "square"}) {
    const Result r = cli({"check", RBCFLOW_SOURCE_DIR "/cases/half-constricted-circular.toml",
                          "--set", std::string("pipe.shape=") + shape});
    ASSERT_EQ(r.code, 0) << r.err;
    std::smatch m;
    const std::regex passage(
        "Q = ([0-9.e+-]+), centreline ([0-9.e+-]+) in the wide section .* from x = ([0-9.]+) to "
        "x = ([0-9.]+) \\(one D0 past the constriction\\) in about ([0-9.e+-]+) steps");
    ASSERT_TRUE(std::regex_search(r.out, m, passage)) << r.out;
    const double q = std::stod(m[1]), u = std::stod(m[2]), from = std::stod(m[3]),
                 to = std::stod(m[4]), steps = std::stod(m[5]);
    const io::Case c =
        io::scaled(io::load_case(RBCFLOW_SOURCE_DIR "/cases/half-constricted-circular.toml"));
    io::Case sc = c;
    sc.pipe->shape = std::string(shape) == "square" ? geometry::PipeShape::square
                                                    : geometry::PipeShape::circular;
    const double expected_q = fluid::constriction_flow_rate(
        io::make_pipe(sc), sc.fluid.pressure_drop, sc.fluid.viscosity_outer);
    EXPECT_NEAR(q / expected_q, 1.0, 5e-3) << shape;  // printed to 3 digits
    const double area =
        std::string(shape) == "square" ? 24.8 * 24.8 : std::numbers::pi * 12.4 * 12.4;
    const double peak_over_mean = std::string(shape) == "square" ? 2.0963 : 2.0;
    EXPECT_NEAR(u / (peak_over_mean * q / area), 1.0, 1e-2) << shape;
    EXPECT_DOUBLE_EQ(from, 5.25);
    EXPECT_DOUBLE_EQ(to, 20 + 2 * 5 + 11);
    EXPECT_NEAR(steps / ((to - from) / u), 1.0, 1e-2) << shape;
  }
}

// check says when the flux correction adds its bulk viscosity (below a viscosity of 1/12).
TEST(Cli, CheckNamesTheFluxCorrectionsBulkViscosity) {
  const std::string half = RBCFLOW_SOURCE_DIR "/cases/half-constricted-circular.toml";
  const Result r = cli({"check", half});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("forcing iterations, flux correction\n"), std::string::npos) << r.out;
  const Result low = cli({"check", half, "--set", "fluid.viscosity_outer=0.0393"});
  ASSERT_EQ(low.code, 0) << low.err;
  EXPECT_NE(low.out.find("flux correction with bulk viscosity 0.1321 (the viscosity is below 1/12)"),
            std::string::npos)
      << low.out;
}

TEST(Cli, RunWritesEveryOutputFile) {
  const fs::path out = scratch("tiny");
  const fs::path c = write_case("tiny", tiny);
  const Result r = cli({"run", c.string(), "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "");  // --quiet
  for (const char* f :
       {"case.toml", "summary.json", "timeseries.csv", "profile_y.csv", "profile_z.csv",
        "fluid_00000000.vti", "fluid_00000020.vti", "fluid_00000040.vti", "series.pvd"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  // case.toml is the case as run: it reads back, with --out applied.
  const io::Case as_run = io::load_case((out / "case.toml").string());
  EXPECT_EQ(as_run.output.directory, out.string());
  EXPECT_EQ(as_run.lattice.ny, 10);
  EXPECT_EQ(as_run.fluid.viscosity_inner, io::Case{}.fluid.viscosity_inner);  // default filled in
  const auto s = nlohmann::json::parse(io::read_file(out / "summary.json"));
  EXPECT_EQ(s["status"], "completed");
  EXPECT_EQ(s["steps_done"], 40);
  EXPECT_NEAR(s["phi_min"].get<double>(), 0.011337, 1e-5);
  EXPECT_NEAR(s["u_max_poiseuille"].get<double>(), 1e-5 * 100 / 0.8, 1e-12);  // G H^2 / (8 mu)
  std::ifstream ts(out / "timeseries.csv");
  std::string header;
  std::getline(ts, header);
  EXPECT_EQ(header, "step,t_star,flow_rate");
  int rows = 0;
  for (std::string line; std::getline(ts, line);)
    ++rows;
  EXPECT_EQ(rows, 5);  // steps 0, 10, 20, 30, 40
  std::ifstream py(out / "profile_y.csv");
  std::getline(py, header);
  EXPECT_EQ(header, "y,ux,uy,uz,p,phi");
}

// The log's first line names the case run: a file, the checkpoint's own case (--restart without
// CASE), or the built-in default case.
TEST(Cli, TheLogNamesTheCaseARestartContinues) {
  const auto first_line = [](const std::string& s) { return s.substr(0, s.find('\n')); };
  const fs::path out = scratch("tiny-label");
  const fs::path c = write_case("tiny-label", tiny);
  const Result first = cli({"run", c.string(), "--out", out.string()});
  ASSERT_EQ(first.code, 0) << first.err;
  EXPECT_EQ(first_line(first.out).find("rbcflow "), 0u) << first.out;
  EXPECT_NE(first_line(first.out).find("case " + c.string()), std::string::npos) << first.out;
  const std::string ckpt = (out / "checkpoint.bin").string();
  const Result more = cli({"run", "--restart", ckpt, "--steps", "50"});
  ASSERT_EQ(more.code, 0) << more.err;
  EXPECT_NE(first_line(more.out).find("no case given: the case saved in the checkpoint " + ckpt),
            std::string::npos)
      << more.out;
  EXPECT_EQ(more.out.find("built-in default"), std::string::npos) << more.out;
}

TEST(Cli, BlowUpStopsWithExitCode1AndAClearMessage) {
  const fs::path out = scratch("blowup");
  const Result r = cli({"run", RBCFLOW_SOURCE_DIR "/cases/channel.toml", "--out", out.string(),
                        "--quiet", "--set", "fluid.pressure_drop=0", "--set",
                        "fluid.body_force=[0.0075, 0.0, 0.0]", "--set", "boundary.y=periodic",
                        "--set", "run.steps=100", "--set", "run.output_every=5"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lines(r.err), 1u);
  EXPECT_NE(r.err.find("velocity above the lattice limit"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("step 15"), std::string::npos) << r.err;
  const auto s = nlohmann::json::parse(io::read_file(out / "summary.json"));
  EXPECT_EQ(s["status"], "failed");
  // Rows of the good steps only.
  std::ifstream ts(out / "timeseries.csv");
  int rows = -1;
  for (std::string line; std::getline(ts, line);)
    ++rows;
  EXPECT_EQ(rows, 3);  // steps 0, 5, 10
}

// --param of rbcflow sweep: values split at top-level commas (an array stays one value), folder
// names a file system can hold; bad forms named. The sweep itself: cli.sweep_runs_reports_and_skips.
TEST(Sweep, ParamSplitsValuesAndNamesFolders) {
  const app::SweepParam p = app::parse_param("cell.0.center=[10.0,8.5,8.5],[12.0,8.5,8.5]");
  EXPECT_EQ(p.key, "cell.0.center");
  ASSERT_EQ(p.values.size(), 2u);
  EXPECT_EQ(p.values[1], "[12.0,8.5,8.5]");
  EXPECT_EQ(app::parse_param("fluid.pressure_drop=1e-6,2e-6,4e-6").values.size(), 3u);
  EXPECT_EQ(app::run_folder("cell.0.center", "[12.0,8.5,8.5]"), "cell.0.center=_12.0_8.5_8.5_");
  EXPECT_EQ(app::run_folder("boundary.y", "\"wall\""), "boundary.y=_wall_");
  for (const char* bad : {"fluid.pressure_drop", "=1,2", "fluid.pressure_drop=1,,2",
                          "fluid.pressure_drop=1,1"}) {
    EXPECT_THROW(app::parse_param(bad), io::InputError) << bad;
  }
}

// [units] (model.md §6): dx = D~0 / D0, dt = s mu_A dx^2 / nu (s: the similarity factor, a step of
// the scaled run standing for s steps of the case's flow), velocities dx / dt; the run's extra
// timeseries columns and summary.json in um, ms and mm/s, consistent with the lattice ones.
TEST(Units, PhysicalScaleAndTheOutputsInPhysicalUnits) {
  io::Case c = io::load_case(std::string(RBCFLOW_SOURCE_DIR) + "/tests/mpi/split-cell.toml",
                             {"units.cell_diameter_um=7.7", "units.plasma_viscosity_pa_s=1.2e-3",
                              "units.density_kg_m3=1025.0", "run.steps=40"});
  const double dx = 7.7e-6 / 7.0, nu = 1.2e-3 / 1025.0, dt = 0.1 * dx * dx / nu;  // mu_A = 0.1
  std::optional<app::PhysicalScale> u = app::physical_scale(c);
  ASSERT_TRUE(u.has_value());
  EXPECT_NEAR(u->dx_um, 1.1, 1e-12);
  EXPECT_NEAR(u->dt_ms, dt * 1e3, 1e-15);
  EXPECT_NEAR(u->velocity_mm_s, dx / dt * 1e3, 1e-9);
  c.similarity.factor = 4;
  u = app::physical_scale(c);
  EXPECT_NEAR(u->dt_ms, 4 * dt * 1e3, 1e-15);
  EXPECT_NEAR(u->velocity_mm_s, dx / dt * 1e3 / 4, 1e-9);
  c.units.reset();
  EXPECT_FALSE(app::physical_scale(c).has_value());

  const fs::path out = scratch("units");
  const Result r = cli({"run", std::string(RBCFLOW_SOURCE_DIR) + "/tests/mpi/split-cell.toml",
                        "--out", out.string(), "--quiet", "--steps", "40", "--set",
                        "units.cell_diameter_um=7.7", "--set", "units.plasma_viscosity_pa_s=1.2e-3",
                        "--set", "units.density_kg_m3=1025.0"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream ts(out / "timeseries.csv");
  std::string header, line, last;
  std::getline(ts, header);
  EXPECT_NE(header.find(",cell0_volume,time_ms,cell0_x_um,cell0_y_um,cell0_z_um,cell0_ux_mm_s,"
                        "cell0_uy_mm_s,cell0_uz_mm_s"),
            std::string::npos)
      << header;
  while (std::getline(ts, line))
    last = line;
  std::vector<double> v;
  std::stringstream row(last);
  for (std::string cell; std::getline(row, cell, ',');)
    v.push_back(std::stod(cell));
  ASSERT_EQ(v.size(), 22u);
  EXPECT_NEAR(v[15], 40 * dt * 1e3, 1e-15);                 // time_ms
  EXPECT_NEAR(v[16], v[3] * 1.1, 1e-12);                    // x_um
  EXPECT_NEAR(v[19], v[6] * dx / dt * 1e3, 1e-9 * v[19]);  // ux_mm_s
  const auto s = nlohmann::json::parse(io::read_file(out / "summary.json"));
  EXPECT_NEAR(s["units"]["dx_um"].get<double>(), 1.1, 1e-12);
  EXPECT_NEAR(s["cells"][0]["final_ux_mm_s"].get<double>(),
              s["cells"][0]["final_ux"].get<double>() * dx / dt * 1e3, 1e-9);
  EXPECT_NEAR(s["units"]["u_max_mm_s"].get<double>(),
              s["u_max_poiseuille"].get<double>() * dx / dt * 1e3, 1e-9);
}
