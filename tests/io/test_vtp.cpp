// VTK PolyData output: the layout of the appended blocks, read back byte by byte.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include "io/vtp.hpp"

namespace {

// The appended block that starts at `offset` (from the XML attribute), as T values.
template <typename T>
std::vector<T> block(const std::string& doc, std::size_t offset) {
  const std::size_t data = doc.find('_', doc.find("encoding=\"raw\">")) + 1;
  std::uint64_t bytes = 0;
  std::memcpy(&bytes, doc.data() + data + offset, sizeof bytes);
  std::vector<T> v(bytes / sizeof(T));
  std::memcpy(v.data(), doc.data() + data + offset + sizeof bytes, bytes);
  return v;
}

std::size_t offset_of(const std::string& doc, const std::string& name) {
  const std::size_t at = doc.find("Name=\"" + name + "\"");
  const std::size_t quote = doc.find("offset=\"", at) + 8;
  return std::stoul(doc.substr(quote));
}

}  // namespace

TEST(Vtp, PolyDataHasPointsTrianglesAndVectors) {
  // A tetrahedron.
  const std::vector<std::array<double, 3>> points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<std::array<int, 3>> triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  const io::PointVectors force{"force", {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {-1, -2, -3.5}}};
  const std::string doc = io::poly_data_vtp(points, triangles, {force});
  EXPECT_NE(doc.find("<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                     "header_type=\"UInt64\">"),
            std::string::npos);
  EXPECT_NE(doc.find("NumberOfPoints=\"4\""), std::string::npos);
  EXPECT_NE(doc.find("NumberOfPolys=\"4\""), std::string::npos);
  EXPECT_NE(doc.find("<PointData Vectors=\"force\">"), std::string::npos);

  EXPECT_EQ(block<double>(doc, offset_of(doc, "force")),
            (std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9, -1, -2, -3.5}));
  EXPECT_EQ(block<double>(doc, offset_of(doc, "Points")),
            (std::vector<double>{0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}));
  EXPECT_EQ(block<std::int64_t>(doc, offset_of(doc, "connectivity")),
            (std::vector<std::int64_t>{0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2}));
  EXPECT_EQ(block<std::int64_t>(doc, offset_of(doc, "offsets")),
            (std::vector<std::int64_t>{3, 6, 9, 12}));
  // Blocks follow one another: force (8 + 96 bytes), then the points.
  EXPECT_EQ(offset_of(doc, "force"), 0u);
  EXPECT_EQ(offset_of(doc, "Points"), 104u);
  EXPECT_EQ(doc.substr(doc.size() - 30), "\n  </AppendedData>\n</VTKFile>\n");
}

TEST(Vtp, WithoutPointDataAndBadInput) {
  const std::vector<std::array<double, 3>> points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::string doc = io::poly_data_vtp(points, {{0, 1, 2}});
  EXPECT_NE(doc.find("<PointData>"), std::string::npos);
  EXPECT_EQ(offset_of(doc, "Points"), 0u);
  EXPECT_THROW(io::poly_data_vtp(points, {{0, 1, 3}}), std::invalid_argument);
  EXPECT_THROW(io::poly_data_vtp(points, {{0, 1, 2}}, {{"v", {{1, 2, 3}}}}), std::invalid_argument);
}
