// rbcflow mesh: one JSON object on stdout, the .vtp file, exit 2 and one line for bad options.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/cli.hpp"
#include "app/mesh_command.hpp"
#include "cli_run.hpp"
#include "io/files.hpp"

namespace fs = std::filesystem;

using cli_test::cli;
using cli_test::lines;
using cli_test::Result;
using cli_test::scratch;

namespace {}  // namespace

TEST(MeshCli, PrintsOneJsonObjectWithTheMeasures) {
  const Result r = cli({"mesh", "--shape", "biconcave", "--diameter", "22", "--subdivisions", "3"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(lines(r.out), 1u);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["vertices"], 258);
  EXPECT_EQ(j["triangles"], 512);
  EXPECT_EQ(j["edges"], 768);
  const double d3 = 22.0 * 22 * 22, d2 = 22.0 * 22;
  EXPECT_NEAR(j["volume"].get<double>() / d3, 0.19675, 0.03 * 0.19675);
  EXPECT_NEAR(j["area"].get<double>() / d2, 2.19277, 0.03 * 2.19277);
  EXPECT_NEAR(j["reduced_volume"].get<double>(), 0.644, 0.005);
  EXPECT_EQ(j["shape"], "biconcave");
}

// n = 0 is the octahedron itself: volume 4/3 r^3 and area 4 sqrt(3) r^2.
TEST(MeshCli, OctahedronHasItsExactVolumeAndArea) {
  const Result r = cli({"mesh", "--shape", "sphere", "--diameter", "2", "--subdivisions", "0"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["vertices"], 6);
  EXPECT_NEAR(j["volume"].get<double>(), 4.0 / 3.0, 1e-15);
  EXPECT_NEAR(j["area"].get<double>(), 4 * std::sqrt(3.0), 1e-14);
}

TEST(MeshCli, WritesThePolyDataFile) {
  const fs::path dir = scratch("vtp");
  fs::create_directories(dir);
  const fs::path file = dir / "cell.vtp";
  const Result r = cli({"mesh", "--shape", "biconcave", "--diameter", "22", "--subdivisions", "3",
                        "--axis", "0,0,1", "--out", file.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["axis"], nlohmann::json::parse("[0.0, 0.0, 1.0]"));
  const std::string doc = io::read_file(file);
  EXPECT_NE(doc.find("<VTKFile type=\"PolyData\""), std::string::npos);
  EXPECT_NE(doc.find("NumberOfPoints=\"258\""), std::string::npos);
  EXPECT_NE(doc.find("NumberOfPolys=\"512\""), std::string::npos);
  EXPECT_NE(doc.find("Name=\"normal\""), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "cell.vtp.tmp"));
  fs::remove_all(dir);
}

// Under mpirun the ranks other than 0 print (to nowhere) and write no file: every rank writing
// the one file through the same temporary made the others' renames fail (tests/CMakeLists.txt,
// mpi.mesh_on_4_ranks_writes_one_file_exit_0, runs it under mpirun).
TEST(MeshCli, OnlyTheWritingRankWritesTheFile) {
  const fs::path dir = scratch("vtp_rank");
  fs::create_directories(dir);
  app::MeshOptions o;
  o.shape = "sphere";
  o.diameter = 4;
  o.subdivisions = 1;
  o.out = (dir / "cell.vtp").string();
  std::ostringstream out, err;
  ASSERT_EQ(app::run_mesh_command(o, out, err, false), 0) << err.str();
  EXPECT_EQ(nlohmann::json::parse(out.str())["vertices"], 18);
  EXPECT_TRUE(fs::is_empty(dir));
  ASSERT_EQ(app::run_mesh_command(o, out, err, true), 0) << err.str();
  EXPECT_TRUE(fs::exists(dir / "cell.vtp"));
  fs::remove_all(dir);
}

struct BadMesh {
  const char* label;
  std::vector<std::string> args;   // after "mesh"
  std::vector<std::string> named;  // what the one line must contain
};

class MeshCliBadInput : public ::testing::TestWithParam<BadMesh> {};

TEST_P(MeshCliBadInput, ExitsWithCode2AndOneLineNamingIt) {
  std::vector<std::string> args = {"mesh"};
  args.insert(args.end(), GetParam().args.begin(), GetParam().args.end());
  const Result r = cli(args);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "");  // no JSON for a bad command
  EXPECT_EQ(lines(r.err), 1u) << r.err;
  for (const std::string& s : GetParam().named)
    EXPECT_NE(r.err.find(s), std::string::npos) << "'" << s << "' not in: " << r.err;
}

const std::vector<std::string> good = {"--diameter", "22", "--subdivisions", "3"};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

const std::vector<BadMesh> bad_meshes = {
    {"unknown_shape", with({"--shape", "cube"}, good), {"--shape", "cube", "sphere or biconcave"}},
    {"zero_diameter",
     {"--shape", "sphere", "--diameter", "0", "--subdivisions", "3"},
     {"--diameter", "0", "positive"}},
    {"negative_diameter",
     {"--shape", "sphere", "--diameter", "-4", "--subdivisions", "3"},
     {"--diameter", "-4", "positive"}},
    {"nan_diameter",
     {"--shape", "sphere", "--diameter", "nan", "--subdivisions", "3"},
     {"--diameter"}},
    {"word_diameter",
     {"--shape", "sphere", "--diameter", "big", "--subdivisions", "3"},
     {"--diameter", "big"}},
    {"subdivisions_7",
     {"--shape", "sphere", "--diameter", "2", "--subdivisions", "7"},
     {"--subdivisions", "7", "0 to 6"}},
    {"subdivisions_negative",
     {"--shape", "sphere", "--diameter", "2", "--subdivisions", "-1"},
     {"--subdivisions", "-1", "0 to 6"}},
    {"subdivisions_fraction",
     {"--shape", "sphere", "--diameter", "2", "--subdivisions", "2.5"},
     {"--subdivisions", "2.5"}},
    {"missing_shape", good, {"--shape"}},
    {"missing_diameter", {"--shape", "sphere", "--subdivisions", "3"}, {"--diameter"}},
    {"missing_subdivisions", {"--shape", "sphere", "--diameter", "2"}, {"--subdivisions"}},
    {"zero_axis",
     with({"--shape", "biconcave", "--axis", "0,0,0"}, good),
     {"--axis", "'0,0,0'", "X,Y,Z"}},
    {"short_axis", with({"--shape", "biconcave", "--axis", "1,2"}, good), {"--axis", "'1,2'"}},
    {"out_not_vtp",
     with({"--shape", "sphere", "--out", "cell.txt"}, good),
     {"--out", "cell.txt", ".vtp"}},
    {"out_folder_missing",
     with({"--shape", "sphere", "--out", "/nonexistent/dir/cell.vtp"}, good),
     {"--out", "/nonexistent/dir/cell.vtp", "does not exist"}},
    {"unknown_option", with({"--shape", "sphere", "--colour", "red"}, good), {"--colour"}},
};

INSTANTIATE_TEST_SUITE_P(Options, MeshCliBadInput, ::testing::ValuesIn(bad_meshes),
                         [](const ::testing::TestParamInfo<BadMesh>& p) {
                           return std::string(p.param.label);
                         });

// A path that cannot be written (here: an existing folder named like the file) exits 2 as well.
TEST(MeshCli, UnwritableOutIsBadInput) {
  const fs::path dir = scratch("unwritable.vtp");
  fs::create_directories(dir);
  const Result r = cli(with({"mesh", "--shape", "sphere", "--out", dir.string()}, good));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("--out '" + dir.string() + "'"), std::string::npos) << r.err;
  fs::remove_all(dir);
  fs::remove(dir.string() + ".tmp");
}

TEST(MeshCli, ListedAmongTheCommands) {
  const Result r = cli({"frobnicate"});
  EXPECT_NE(r.err.find("run, check, sweep, mesh, bench"), std::string::npos) << r.err;
  EXPECT_EQ(cli({"mesh", "--help"}).code, 0);
}
