#pragma once
// VTK XML output (ImageData with raw appended binary data; a ParaView collection file).
#include <filesystem>
#include <string>
#include <vector>

#include "fluid/grid.hpp"

namespace io {

// The fluid fields phi, p (scalars) and u (vector) as a .vti document.
std::string image_data_vti(const fluid::Box& box, const fluid::Fields& f);

struct SeriesEntry {
  double time;
  std::string file;
};
// series.pvd listing the snapshots as a time series.
std::string collection_pvd(const std::vector<SeriesEntry>& entries);

}  // namespace io
