// One cell in the fluid, end to end (model.md §5): rest, relaxation, a capsule carried along a
// pipe, restart bit for bit, failure detection and interruption.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "../fluid/steady.hpp"
#include "../precision/tolerance.hpp"
#include "app/simulation.hpp"
#include "cli_run.hpp"
#include "coupling/coupling.hpp"
#include "fluid/analytic.hpp"
#include "io/checkpoint.hpp"
#include "io/csv.hpp"
#include "io/files.hpp"
#include "membrane/shape.hpp"

using cli_test::cli;
using cli_test::scratch;

namespace {

// A periodic box of fluid at rest with one cell in the middle.
std::string resting_cell(double modulus, double viscosity = 0.1) {
  const std::string mu = io::format_number(viscosity), k = io::format_number(modulus);
  return "[lattice]\nnx = 24\nny = 24\nnz = 24\n[fluid]\nviscosity_outer = " + mu +
         "\nviscosity_inner = " + mu + "\nviscosity_membrane = " + mu +
         "\npressure_drop = 0.0\n[boundary]\ny = \"periodic\"\nz = \"periodic\"\n[[cell]]\n"
         "diameter = 12.0\ncenter = [11.5, 11.5, 11.5]\nstretch_modulus = " +
         k + "\nlocal_area_modulus = " + k + "\nglobal_area_modulus = " + k +
         "\nvolume_modulus = " + k + "\n";
}

double max_vertex_speed(const coupling::Cell& c) {
  double m = 0;
  for (const membrane::Vec3& v : c.velocity)
    m = std::max(m, membrane::norm(v));
  return m;
}

// RMS distance of the vertices from the reference shape, centroids put together.
double shape_error(const coupling::Cell& c, const std::vector<membrane::Vec3>& ref) {
  const membrane::Vec3 a = membrane::centroid(c.x), b = membrane::centroid(ref);
  double s = 0;
  for (std::size_t j = 0; j < ref.size(); ++j) {
    const membrane::Vec3 d = (c.x[j] - a) - (ref[j] - b);
    s += membrane::dot(d, d);
  }
  return std::sqrt(s / double(ref.size()));
}

}  // namespace

TEST(CellRuns, CellAtRestInFluidAtRestStaysAtRest) {
  const io::Case c = io::parse_case(resting_cell(1e-3), "rest");
  app::Simulation sim = app::make_simulation(c);
  const membrane::Vec3 start = membrane::centroid(sim.membranes.cells[0].x);
  double fastest = 0;
  for (int n = 0; n < 300; ++n) {
    app::time_step(sim);
    fastest = std::max(fastest, max_vertex_speed(sim.membranes.cells[0]));
  }
  const double drift = membrane::norm(membrane::centroid(sim.membranes.cells[0].x) - start);
  std::printf("cell at rest, 300 steps: centroid drift %.3e, fastest vertex %.3e, fluid %.3e\n",
              drift, fastest, fluid::max_speed(sim.fluid));
  EXPECT_LT(drift, 1e-6);
  EXPECT_LT(fastest, 1e-9);
}

namespace {

struct Relaxation {
  double start, end, worst_volume, phi_drift;
};

// A biconcave cell stretched 15 % along y and squeezed as much along z (same volume) in fluid at
// rest, 2000 steps.
Relaxation relax(const std::string& vertex_velocity, bool volume_correction = false) {
  const io::Case c =
      io::parse_case(resting_cell(2e-3) + "[coupling]\nvertex_velocity = \"" + vertex_velocity +
                         "\"\nvolume_correction = " + (volume_correction ? "true" : "false") + "\n",
                     "relax");
  app::Simulation sim = app::make_simulation(c);
  coupling::Cell& cell = sim.membranes.cells[0];
  const std::vector<membrane::Vec3> ref = cell.x;
  const membrane::Vec3 mid = membrane::centroid(ref);
  for (membrane::Vec3& v : cell.x) {
    v.y = mid.y + 1.15 * (v.y - mid.y);
    v.z = mid.z + (v.z - mid.z) / 1.15;
  }
  const double phi0 = fluid::total_phi(sim.fluid);
  Relaxation r{shape_error(cell, ref), 0, 0, 0};
  for (int n = 0; n < 2000; ++n) {
    app::time_step(sim);
    if (n % 50 == 49)
      r.worst_volume = std::max(r.worst_volume, std::abs(coupling::measure(cell).volume - 1.0));
  }
  r.end = shape_error(cell, ref);
  r.phi_drift = std::abs(fluid::total_phi(sim.fluid) - phi0) / phi0;
  std::printf(
      "deformed cell, vertex velocity %s%s, 2000 steps: shape error %.4f -> %.4f (%.1f %%), worst "
      "volume change %.3e, sum phi drift %.2e\n",
      vertex_velocity.c_str(), volume_correction ? " + volume correction" : "", r.start, r.end,
      100 * r.end / r.start, r.worst_volume, r.phi_drift);
  return r;
}

}  // namespace

TEST(CellRuns, DeformedCellRelaxesTowardsItsReferenceShape) {
  const Relaxation r = relax("time_centred");
  EXPECT_LT(r.end, 0.5 * r.start);
  EXPECT_LT(r.worst_volume, 0.01);
  // Σφ conserved to round-off; in single each node's φ is rounded to float at every step (3.2e-9
  // measured over the 2000 steps).
  EXPECT_LT(r.phi_drift, rbcflow_test::tolerance(1e-10, 3e-8));
}

// The paper's literal Eq. 25 (vertices carried by u(t)): the same cell inflates instead, because
// u is not divergence-free next to the membrane (docs/validation.md, "Cells"). Pinned so that a
// change of it is noticed.
TEST(CellRuns, WithTheLiteralEq25TheCellInflates) {
  const Relaxation r = relax("eq25");
  EXPECT_GT(r.worst_volume, 0.01);
}

// coupling.volume_correction on the relaxing cell: the volume stays the reference one to
// round-off (without it: 1.2e-3), and the relaxation is the same to a few per cent. (It is no
// cure for Eq. 25: there the volume is held too, but the shape error still grows, 0.69 -> 0.88.)
TEST(CellRuns, TheVolumeCorrectionHoldsTheVolumeAndKeepsTheRelaxation) {
  const Relaxation plain = relax("time_centred");
  const Relaxation r = relax("time_centred", true);
  EXPECT_LT(r.worst_volume, 1e-11);
  EXPECT_NEAR(r.end / plain.end, 1.0, 0.05);
}

// A spherical capsule (D0/D = 0.4) on the axis of a straight pipe moves faster than the mean flow
// and slower than the centreline of the flow without it, and stays on the axis.
TEST(CellRuns, CapsuleOnThePipeAxisMovesBetweenMeanAndCentrelineVelocity) {
  const std::string flow =
      "[fluid]\nviscosity_outer = 0.1\nviscosity_inner = 0.1\nviscosity_membrane = 0.1\n"
      "pressure_drop = PD\n[boundary]\ny = \"wall\"\nz = \"wall\"\n[pipe]\ndiameter = 20.4\n";
  const auto with_drop = [&](double dp) {
    std::string s = flow;
    s.replace(s.find("PD"), 2, io::format_number(dp));
    return s;
  };
  const double G = 1e-5;
  // The pipe alone (a short periodic piece is the same flow) to steady state.
  const io::Case pipe =
      io::parse_case("[lattice]\nnx = 4\nny = 26\nnz = 26\n" + with_drop(4 * G), "pipe");
  app::Simulation bare = app::make_simulation(pipe);
  testing_support::run_to_steady(
      bare.fluid.now.ux, [&] { app::time_step(bare); }, 1e-7, 100000, 500);
  const double u_centre = fluid::axis_velocity(bare.fluid.box, bare.fluid.now, 2, 12.5, 12.5);

  const io::Case c = io::parse_case(
      "[lattice]\nnx = 32\nny = 26\nnz = 26\n" + with_drop(32 * G) +
          "[[cell]]\nshape = \"sphere\"\ndiameter = 8.0\ncenter = [10.0, 12.5, 12.5]\n"
          "subdivisions = 2\nstretch_modulus = 1e-3\nlocal_area_modulus = 1e-3\n"
          "global_area_modulus = 1e-3\nvolume_modulus = 1e-3\n",
      "capsule");
  app::Simulation sim = app::make_simulation(c);
  double u = 0, previous = 0, off_axis = 0;
  for (int block = 0; block < 40; ++block) {
    const double x0 = membrane::centroid(sim.membranes.cells[0].x).x;
    for (int n = 0; n < 100; ++n)
      app::time_step(sim);
    const membrane::Vec3 m = membrane::centroid(sim.membranes.cells[0].x);
    previous = u;
    u = (m.x - x0) / 100;
    off_axis = std::max({off_axis, std::abs(m.y - 12.5), std::abs(m.z - 12.5)});
    if (block > 10 && std::abs(u - previous) < 1e-4 * u) break;
  }
  std::printf(
      "capsule D0/D = 0.39: velocity %.6e = %.4f of the centreline %.6e (change over the last "
      "100 steps %.1e), largest distance from the axis %.2e\n",
      u, u / u_centre, u_centre, std::abs(u - previous) / u, off_axis);
  EXPECT_GT(u, 0.5 * u_centre);
  EXPECT_LT(u, u_centre);
  EXPECT_LT(std::abs(u - previous), 1e-3 * u);  // steady
  EXPECT_LT(off_axis, 1e-8);
}

// A scaled-down Fig. 8 case: a biconcave cell facing the flow on the axis of a straight pipe
// becomes a parachute: Gamma rises well above the disk's 0.33 and the rear face turns concave
// (the rim trails behind the centre of the rear face).
TEST(CellRuns, BiconcaveCellInAStraightPipeBecomesAParachute) {
  const io::Case c = io::parse_case(
      "[lattice]\nnx = 48\nny = 30\nnz = 30\n[fluid]\nviscosity_outer = 0.1\n"
      "viscosity_inner = 0.1\nviscosity_membrane = 0.1\npressure_drop = 2.4e-3\n"
      "[boundary]\ny = \"wall\"\nz = \"wall\"\n[pipe]\ndiameter = 24.0\n[[cell]]\n"
      "diameter = 12.0\ncenter = [12.0, 14.5, 14.5]\nstretch_modulus = 1e-3\n"
      "local_area_modulus = 1e-3\nglobal_area_modulus = 1e-3\nvolume_modulus = 1e-3\n",
      "parachute");
  app::Simulation sim = app::make_simulation(c);
  const coupling::Cell& cell = sim.membranes.cells[0];
  const double gamma0 = coupling::measure(cell).gamma;
  for (int n = 0; n < 1500; ++n)
    app::time_step(sim);
  const coupling::CellState st = coupling::measure(cell);
  // The rear face: the upstream-most vertex near the axis (r < 0.15 D0) against the upstream-most
  // vertex of the rim (r > 0.4 D0).
  double centre_rear = 1e300, rim_rear = 1e300;
  for (const membrane::Vec3& v : cell.x) {
    const double r = std::hypot(v.y - st.centroid.y, v.z - st.centroid.z);
    if (r < 0.15 * 12) centre_rear = std::min(centre_rear, v.x);
    if (r > 0.4 * 12) rim_rear = std::min(rim_rear, v.x);
  }
  std::printf(
      "parachute, 1500 steps: Gamma %.4f -> %.4f, rear face centre at x = %.3f, rim at %.3f "
      "(trails by %.3f), u = %.4e, volume %.5f, area %.5f\n",
      gamma0, st.gamma, centre_rear, rim_rear, centre_rear - rim_rear, st.velocity.x, st.volume,
      st.area);
  EXPECT_NEAR(gamma0, 0.33, 0.01);
  EXPECT_GT(st.gamma, 1.3 * gamma0);
  EXPECT_GT(centre_rear - rim_rear, 1.0);  // concave rear: the rim at least a lattice unit behind
  EXPECT_NEAR(st.volume, 1.0, 0.05);
}

namespace {

// A small pipe with one cell for the command-line runs.
std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    lines.push_back(line);
  return lines;
}

// The value in column `col` of a CSV row, and the column of a header's name.
double field_of(const std::string& row, std::size_t col) {
  std::istringstream in(row);
  std::string cell;
  for (std::size_t c = 0; c <= col; ++c)
    std::getline(in, cell, ',');
  return std::stod(cell);
}
std::size_t column_of(const std::string& header, const std::string& name) {
  std::istringstream in(header);
  std::string cell;
  for (std::size_t c = 0; std::getline(in, cell, ','); ++c)
    if (cell == name) return c;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

std::filesystem::path small_case(const std::filesystem::path& dir, double pressure_drop) {
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "case.toml";
  std::ofstream(file)
      << "[lattice]\nnx = 24\nny = 18\nnz = 18\n[fluid]\nviscosity_outer = 0.1\n"
         "viscosity_inner = 0.05\nviscosity_membrane = 0.05\npressure_drop = "
      << io::format_number(pressure_drop)
      << "\n[boundary]\ny = \"wall\"\nz = \"wall\"\n[pipe]\ndiameter = 13.0\n"
         "[[cell]]\ndiameter = 7.0\ncenter = [6.0, 8.5, 8.5]\nsubdivisions = 2\n"
         "stretch_modulus = 1e-3\nlocal_area_modulus = 1e-3\nglobal_area_modulus = 1e-3\n"
         "volume_modulus = 1e-3\n[run]\nsteps = 60\noutput_every = 10\nsnapshot_every = 30\n"
         "checkpoint_every = 20\n[output]\nprofiles = false\n";
  return file;
}

}  // namespace

TEST(CellRuns, RestartContinuesBitForBit) {
  const std::filesystem::path dir = scratch("restart");
  const std::filesystem::path file = small_case(dir, 2e-3);
  const std::string a = (dir / "whole").string(), b = (dir / "split").string();
  ASSERT_EQ(cli({"run", file.string(), "--out", a, "--quiet", "--threads", "2"}).code, 0);
  ASSERT_EQ(
      cli({"run", file.string(), "--out", b, "--quiet", "--steps", "30", "--threads", "2"}).code,
      0);
  const cli_test::Result r =
      cli({"run", "--restart", b + "/checkpoint.bin", "--steps", "60", "--quiet"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(io::read_file(a + "/timeseries.csv"), io::read_file(b + "/timeseries.csv"));
  const io::Checkpoint ca = io::read_checkpoint(a + "/checkpoint.bin");
  const io::Checkpoint cb = io::read_checkpoint(b + "/checkpoint.bin");
  EXPECT_EQ(ca.integer("step"), 60);
  EXPECT_EQ(cb.integer("step"), 60);
  for (const char* name : {"phi", "p", "ux", "uy", "uz", "cell0.x", "cell0.velocity"}) {
    const std::vector<double>&u = ca.array(name), &v = cb.array(name);
    ASSERT_EQ(u.size(), v.size());
    EXPECT_EQ(0, std::memcmp(u.data(), v.data(), u.size() * sizeof(double))) << name;
  }
  // The rows of the first run and of its continuation, and the snapshots of both parts.
  EXPECT_EQ(cli_test::lines(io::read_file(b + "/timeseries.csv")), 8u);  // header and 0..60
  EXPECT_NE(io::read_file(b + "/series.pvd").find("cell_00000060.vtp"), std::string::npos);
  // A split off the output grid (25, output_every = 10): the same rows and maxima again.
  const std::string c25 = (dir / "split25").string();
  ASSERT_EQ(
      cli({"run", file.string(), "--out", c25, "--quiet", "--steps", "25", "--threads", "2"}).code,
      0);
  {  // The first part's summary counts its last row (25); its checkpoint, which the restart
     // continues, only the rows on the grid (10, 20), as the uninterrupted run has them. (The
     // cell still speeds up at step 25, so its last row is the largest u.)
    const std::vector<std::string> rows = split_lines(io::read_file(c25 + "/timeseries.csv"));
    ASSERT_EQ(rows.size(), 5u);  // header, 0, 10, 20, 25
    const std::size_t col = column_of(rows[0], "cell0_ux");
    const double u10 = field_of(rows[2], col), u20 = field_of(rows[3], col),
                 u25 = field_of(rows[4], col);
    ASSERT_GT(u25, std::max(u10, u20));
    EXPECT_EQ(io::read_checkpoint(c25 + "/checkpoint.bin").array("record.max_ux").at(0),
              std::max(u10, u20));
    const auto j = nlohmann::json::parse(io::read_file(c25 + "/summary.json"));
    EXPECT_EQ(j["cells"][0]["max_ux"].get<double>(), u25);
  }
  ASSERT_EQ(cli({"run", "--restart", c25 + "/checkpoint.bin", "--steps", "60", "--quiet"}).code, 0);
  EXPECT_EQ(io::read_file(a + "/timeseries.csv"), io::read_file(c25 + "/timeseries.csv"));
  const auto summary_cell = [](const std::string& folder) {
    const std::string j = io::read_file(folder + "/summary.json");
    return j.substr(j.find("\"cells\""), j.find("\"channel_width\"") - j.find("\"cells\""));
  };
  EXPECT_EQ(summary_cell(a), summary_cell(c25));
  EXPECT_EQ(io::read_file(a + "/series.pvd"), io::read_file(c25 + "/series.pvd"));
  // A checkpoint of another case is refused.
  const cli_test::Result other = cli({"run", file.string(), "--restart", b + "/checkpoint.bin",
                                      "--set", "fluid.pressure_drop=1e-3", "--steps", "90"});
  EXPECT_EQ(other.code, 2);
  EXPECT_NE(other.err.find("another case"), std::string::npos) << other.err;
}

// A restart into another folder (--out) makes it, carries the rows up to the checkpoint over from
// the series beside the checkpoint and goes on: that folder's series is the uninterrupted run's.
// Its series.pvd lists the snapshots it holds; the first folder is left as it was.
TEST(CellRuns, RestartIntoAnotherFolderCarriesTheSeriesOn) {
  const std::filesystem::path dir = scratch("restart-elsewhere");
  const std::filesystem::path file = small_case(dir, 2e-3);
  const std::string a = (dir / "whole").string(), b = (dir / "first").string(),
                    c = (dir / "then" / "second").string();
  ASSERT_EQ(cli({"run", file.string(), "--out", a, "--quiet", "--threads", "2"}).code, 0);
  ASSERT_EQ(
      cli({"run", file.string(), "--out", b, "--quiet", "--steps", "30", "--threads", "2"}).code,
      0);
  const std::string first_series = io::read_file(b + "/timeseries.csv");
  const cli_test::Result r =
      cli({"run", "--restart", b + "/checkpoint.bin", "--out", c, "--steps", "60", "--quiet"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(io::read_file(a + "/timeseries.csv"), io::read_file(c + "/timeseries.csv"));
  EXPECT_EQ(io::read_file(b + "/timeseries.csv"), first_series);
  EXPECT_EQ(io::read_checkpoint(b + "/checkpoint.bin").integer("step"), 30);
  EXPECT_EQ(io::read_checkpoint(c + "/checkpoint.bin").integer("step"), 60);
  const std::string pvd = io::read_file(c + "/series.pvd");
  EXPECT_NE(pvd.find("cell_00000060.vtp"), std::string::npos) << pvd;
  EXPECT_EQ(pvd.find("fluid_00000030.vti"), std::string::npos) << pvd;  // in the first folder
  EXPECT_NE(io::read_file(b + "/series.pvd").find("fluid_00000030.vti"), std::string::npos);
}

// An output folder that cannot be made is said in one line, exit 1, before any step.
TEST(CellRuns, AnOutputFolderThatCannotBeMadeFailsWithExitOne) {
  const std::filesystem::path dir = scratch("unwritable-out");
  const std::filesystem::path file = small_case(dir, 2e-3);
  const std::string out = (dir / "case.toml" / "out").string();  // below a file
  const cli_test::Result r = cli({"run", file.string(), "--out", out, "--quiet"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(cli_test::lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("cannot create output directory"), std::string::npos) << r.err;
}

// With coupling.volume_correction the restart is exact as well, and the correction's size, which
// the summary reports over the output steps, is the same across the split.
TEST(CellRuns, RestartWithTheVolumeCorrectionContinuesBitForBit) {
  const std::filesystem::path dir = scratch("restart-volume");
  const std::filesystem::path file = small_case(dir, 2e-3);
  const std::string a = (dir / "whole").string(), b = (dir / "split").string();
  const std::string on = "coupling.volume_correction=true";
  ASSERT_EQ(cli({"run", file.string(), "--out", a, "--quiet", "--set", on}).code, 0);
  ASSERT_EQ(cli({"run", file.string(), "--out", b, "--quiet", "--set", on, "--steps", "25"}).code,
            0);
  ASSERT_EQ(cli({"run", "--restart", b + "/checkpoint.bin", "--steps", "60", "--quiet"}).code, 0);
  EXPECT_EQ(io::read_file(a + "/timeseries.csv"), io::read_file(b + "/timeseries.csv"));
  const std::string sa = io::read_file(a + "/summary.json"),
                    sb = io::read_file(b + "/summary.json");
  const auto value = [](const std::string& j, const std::string& key) {
    const std::size_t at = j.find("\"" + key + "\"");
    return at == std::string::npos ? std::string("missing")
                                   : j.substr(at, j.find_first_of(",}", at) - at);
  };
  EXPECT_EQ(value(sa, "volume_correction_max"), value(sb, "volume_correction_max"));
  EXPECT_NE(value(sa, "volume_correction_max"), "missing");
  const std::vector<double>& v =
      io::read_checkpoint(a + "/checkpoint.bin").array("record.max_volume_correction");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_GT(v[0], 0.0);
}

TEST(CellRuns, UnstableRunStopsWithExitOneAndAReadableCheckpoint) {
  const std::filesystem::path dir = scratch("unstable");
  // The drive accelerates the flow by about 2e-3 per step: past the limit 0.1 after some checks.
  const std::filesystem::path file = small_case(dir, 0.05);
  const std::string out = (dir / "out").string();
  const cli_test::Result r = cli({"run", file.string(), "--out", out, "--quiet", "--steps", "400",
                                  "--set", "run.checkpoint_every=0"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(cli_test::lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("run failed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("at step"), std::string::npos) << r.err;
  // The volume check or the velocity limit, whichever fires first.
  EXPECT_TRUE(r.err.find("volume changed") != std::string::npos ||
              r.err.find("velocity above the lattice limit") != std::string::npos)
      << r.err;
  const io::Checkpoint cp = io::read_checkpoint(out + "/checkpoint.bin");
  EXPECT_GE(cp.integer("step"), 10);  // a state after some good checks, not the start
  std::printf("unstable run: %s  last good checkpoint at step %lld\n", r.err.c_str(),
              static_cast<long long>(cp.integer("step")));
  // The rows of the good steps are kept: header, step 0 and one per check passed.
  EXPECT_EQ(cli_test::lines(io::read_file(out + "/timeseries.csv")),
            std::size_t(cp.integer("step") / 10 + 2));
  double fastest = 0;
  for (const char* c : {"ux", "uy", "uz"})
    for (double v : cp.array(c))
      fastest = std::max(fastest, std::abs(v));
  EXPECT_LE(fastest, 0.1);  // the last good state
  EXPECT_NE(io::read_file(out + "/summary.json").find("\"status\": \"failed\""), std::string::npos);
}

TEST(CellRuns, SigtermWritesACheckpointAndTheRunContinues) {
  const std::filesystem::path dir = scratch("sigterm");
  const std::filesystem::path file = small_case(dir, 2e-3);
  const std::string out = (dir / "out").string();
  std::thread stopper([&out] {  // once the run writes its rows, its handlers are installed
    const std::filesystem::path rows = std::filesystem::path(out) / "timeseries.csv";
    for (int i = 0; i < 600 && !std::filesystem::exists(rows); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::raise(SIGTERM);
  });
  const cli_test::Result r = cli({"run", file.string(), "--out", out, "--quiet", "--steps",
                                  "10000000", "--set", "run.checkpoint_every=0"});
  stopper.join();
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("interrupted by SIGTERM"), std::string::npos) << r.err;
  const io::Checkpoint cp = io::read_checkpoint(out + "/checkpoint.bin");
  const long step = long(cp.integer("step"));
  EXPECT_GT(step, 0);
  EXPECT_NE(io::read_file(out + "/summary.json").find("\"status\": \"interrupted\""),
            std::string::npos);
  const cli_test::Result more = cli({"run", "--restart", out + "/checkpoint.bin", "--steps",
                                     std::to_string(step + 5), "--quiet"});
  EXPECT_EQ(more.code, 0) << more.err;
  EXPECT_EQ(io::read_checkpoint(out + "/checkpoint.bin").integer("step"), step + 5);
}
