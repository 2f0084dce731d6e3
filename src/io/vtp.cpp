#include "io/vtp.hpp"

#include "io/vtk.hpp"

#include <cstdint>
#include <span>
#include <sstream>
#include <stdexcept>

namespace io {

namespace {

std::span<const double> flat(const std::vector<std::array<double, 3>>& v) {
  return {v.empty() ? nullptr : v.front().data(), 3 * v.size()};
}

}  // namespace

std::string poly_data_vtp(const std::vector<std::array<double, 3>>& points,
                          const std::vector<std::array<int, 3>>& triangles,
                          const std::vector<PointVectors>& vectors) {
  std::vector<std::int64_t> connectivity, offsets;
  connectivity.reserve(3 * triangles.size());
  offsets.reserve(triangles.size());
  for (const auto& t : triangles) {
    for (int v : t) {
      if (v < 0 || std::size_t(v) >= points.size())
        throw std::invalid_argument("vtp: triangle vertex " + std::to_string(v) + " out of range");
      connectivity.push_back(v);
    }
    offsets.push_back(std::int64_t(connectivity.size()));
  }

  std::string data;
  auto array = [&](const std::string& attributes) {
    return "        <DataArray " + attributes + " format=\"appended\" offset=\"" +
           std::to_string(data.size()) + "\"/>\n";
  };
  std::ostringstream s;
  s << "<?xml version=\"1.0\"?>\n"
    << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
       "header_type=\"UInt64\">\n"
    << "  <PolyData>\n"
    << "    <Piece NumberOfPoints=\"" << points.size() << "\" NumberOfVerts=\"0\" "
    << "NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" << triangles.size() << "\">\n";
  s << "      <PointData" << (vectors.empty() ? "" : " Vectors=\"" + vectors.front().name + "\"")
    << ">\n";
  for (const PointVectors& v : vectors) {
    if (v.values.size() != points.size())
      throw std::invalid_argument("vtp: point data '" + v.name + "' needs one value per point");
    s << array("type=\"Float64\" Name=\"" + v.name + "\" NumberOfComponents=\"3\"");
    append_block(data, flat(v.values));
  }
  s << "      </PointData>\n"
    << "      <Points>\n"
    << array("type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"");
  append_block(data, flat(points));
  s << "      </Points>\n"
    << "      <Polys>\n"
    << array("type=\"Int64\" Name=\"connectivity\"");
  append_block(data, std::span<const std::int64_t>(connectivity));
  s << array("type=\"Int64\" Name=\"offsets\"");
  append_block(data, std::span<const std::int64_t>(offsets));
  s << "      </Polys>\n"
    << "    </Piece>\n"
    << "  </PolyData>\n"
    << "  <AppendedData encoding=\"raw\">\n   _";
  std::string out = s.str();
  out += data;
  out += "\n  </AppendedData>\n</VTKFile>\n";
  return out;
}

}  // namespace io
