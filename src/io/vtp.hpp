#pragma once
// VTK XML PolyData (.vtp) of a triangulated surface, with raw appended binary data like the
// ImageData of vtk.hpp: points, triangles as Polys (connectivity, offsets), point-data vectors.
#include <array>
#include <string>
#include <vector>

namespace io {

struct PointVectors {
  std::string name;
  std::vector<std::array<double, 3>> values;  // one per point
};

// The .vtp document. Throws std::invalid_argument if a triangle names a point that does not
// exist or a vector array does not have one value per point.
std::string poly_data_vtp(const std::vector<std::array<double, 3>>& points,
                          const std::vector<std::array<int, 3>>& triangles,
                          const std::vector<PointVectors>& vectors = {});

}  // namespace io
