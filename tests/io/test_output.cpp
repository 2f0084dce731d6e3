// Output writers: round-trip numbers, VTK ImageData layout, atomic writes.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/csv.hpp"
#include "io/files.hpp"
#include "io/vtk.hpp"

TEST(Csv, NumbersRoundTripADouble) {
  for (double v : {0.1, 1.0 / 3.0, -2.5e-17, 6.02214076e23, 0.0, 1e5, -3e5, 1e15, 2.5e6}) {
    EXPECT_EQ(std::stod(io::format_number(v)), v);
  }
  EXPECT_EQ(io::csv_row({1, 0.5}), "1,0.5\n");
  // A step column reads as an integer at any step (to_chars alone gives "1e+05", "2e+06").
  EXPECT_EQ(io::format_number(100000.0), "100000");
  EXPECT_EQ(io::format_number(2000000.0), "2000000");
  EXPECT_EQ(io::format_number(-300000.0), "-300000");
  EXPECT_EQ(io::format_number(123456789.0), "123456789");
  EXPECT_EQ(io::format_number(2.5e6), "2500000");
  EXPECT_EQ(io::format_number(0.0), "0");
  EXPECT_EQ(io::format_number(-0.0), "-0");
  EXPECT_EQ(io::format_number(1e20), "1e+20");  // beyond 1e15: the shortest form
  EXPECT_EQ(io::format_number(2.5), "2.5");
}

TEST(Vtk, ImageDataHasTheFieldsAsAppendedBinary) {
  const fluid::Box box(3, 2, 2, fluid::Face::wall, fluid::Face::periodic);
  fluid::Fields f(box.size());
  for (std::size_t n = 0; n < box.size(); ++n)
    f.phi[n] = 1e9;  // the rows' padding (no node): not written
  double k = 0;      // the nodes' values their place in the order (x, y, z)
  for (int z = 0; z < box.nz; ++z)
    for (int y = 0; y < box.ny; ++y)
      for (int x = 0; x < box.nx; ++x, ++k) {
        f.phi[box.index(x, y, z)] = 0.5 + k;
        f.ux[box.index(x, y, z)] = -k;
      }
  const std::string doc = io::image_data_vti(box, f);
  EXPECT_NE(doc.find("WholeExtent=\"0 2 0 1 0 1\""), std::string::npos);
  EXPECT_NE(doc.find("Name=\"phi\""), std::string::npos);
  EXPECT_NE(doc.find("Name=\"u\" NumberOfComponents=\"3\""), std::string::npos);
  // The first block after '_' is phi: a UInt64 byte count then the values.
  const std::size_t start = doc.find("encoding=\"raw\">");
  ASSERT_NE(start, std::string::npos);
  const std::size_t data = doc.find('_', start) + 1;
  std::uint64_t bytes = 0;
  std::memcpy(&bytes, doc.data() + data, sizeof bytes);
  EXPECT_EQ(bytes, box.nodes() * sizeof(double));
  for (std::size_t n = 0; n < box.nodes(); ++n) {  // the nodes alone, in order
    double phi = 0;
    std::memcpy(&phi, doc.data() + data + sizeof bytes + n * sizeof(double), sizeof phi);
    EXPECT_EQ(phi, 0.5 + double(n));
  }
  // The offset of u: two blocks of (8 + 12 * 8) bytes.
  EXPECT_NE(doc.find("Name=\"u\" NumberOfComponents=\"3\" format=\"appended\" offset=\"208\""),
            std::string::npos);
}

TEST(Vtk, CollectionListsTheSnapshots) {
  const std::string pvd =
      io::collection_pvd({{0, "fluid_00000000.vti"}, {100, "fluid_00000100.vti"}});
  EXPECT_NE(pvd.find("timestep=\"100\" group=\"\" part=\"0\" file=\"fluid_00000100.vti\""),
            std::string::npos);
}

TEST(Files, AtomicWriteReplacesAndLeavesNoTemporary) {
  const auto dir = std::filesystem::temp_directory_path() / "rbcflow_test_files";
  std::filesystem::remove_all(dir);
  io::ensure_directory(dir / "a" / "b");
  const auto file = dir / "a" / "b" / "x.txt";
  io::write_file_atomic(file, "first");
  io::write_file_atomic(file, "second");
  EXPECT_EQ(io::read_file(file), "second");
  EXPECT_FALSE(std::filesystem::exists(dir / "a" / "b" / "x.txt.tmp"));
  EXPECT_THROW(io::write_file_atomic(dir / "missing" / "y.txt", "z"), io::OutputError);
  // A failed rename (the target is a non-empty directory) keeps the target and no temporary.
  io::ensure_directory(dir / "busy" / "inside");
  EXPECT_THROW(io::write_file_atomic(dir / "busy", "z"), io::OutputError);
  EXPECT_TRUE(std::filesystem::is_directory(dir / "busy" / "inside"));
  EXPECT_FALSE(std::filesystem::exists(dir / "busy.tmp"));
  std::filesystem::remove_all(dir);
}

TEST(Csv, ResumeKeepsTheRowsUpToTheCheckpointAndAppends) {
  const auto dir = std::filesystem::temp_directory_path() / "rbcflow_test_resume";
  std::filesystem::remove_all(dir);
  io::ensure_directory(dir);
  const auto file = dir / "timeseries.csv";
  {
    io::CsvAppender a(file, {"step", "q"});
    for (int s = 0; s <= 50; s += 10)
      a.row({double(s), 0.5 * s});
  }
  // A row cut short by a crash at the end.
  { std::ofstream(file, std::ios::app) << "60,3"; }
  {
    io::CsvAppender b = io::CsvAppender::resume(file, {"step", "q"}, 30);
    b.row({40.0, 99.0});
  }
  EXPECT_EQ(io::read_file(file), "step,q\n0,0\n10,5\n20,10\n30,15\n40,99\n");
  EXPECT_THROW(io::CsvAppender::resume(file, {"step", "other"}, 30), io::OutputError);
  std::filesystem::remove(file);  // a missing table starts afresh
  io::CsvAppender::resume(file, {"step", "q"}, 30).row({40.0, 1.0});
  EXPECT_EQ(io::read_file(file), "step,q\n40,1\n");
  std::filesystem::remove_all(dir);
}

TEST(Vtk, MembraneFlagAndCellPartsInTheSnapshots) {
  const fluid::Box box(3, 2, 2, fluid::Face::wall, fluid::Face::periodic);
  const fluid::Fields f(box.size());
  const std::vector<std::size_t> flagged = {1, 4};
  const std::string doc = io::image_data_vti(box, f, flagged);
  EXPECT_NE(doc.find("Name=\"membrane\""), std::string::npos);
  EXPECT_EQ(io::image_data_vti(box, f).find("membrane"), std::string::npos);
  const std::string pvd =
      io::collection_pvd({{100, "fluid_00000100.vti", 0}, {100, "cell_00000100.vtp", 1}});
  EXPECT_NE(pvd.find("part=\"1\" file=\"cell_00000100.vtp\""), std::string::npos);
}
