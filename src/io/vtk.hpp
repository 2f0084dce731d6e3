#pragma once
// VTK XML output (ImageData with raw appended binary data; a ParaView collection file).
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "fluid/grid.hpp"

namespace io {

// One raw appended-data block of a VTK XML file: its size in bytes as UInt64 (header_type),
// then the values.
template <typename T>
void append_block(std::string& data, std::span<const T> values) {
  const std::uint64_t bytes = values.size_bytes();
  data.append(reinterpret_cast<const char*>(&bytes), sizeof bytes);
  data.append(reinterpret_cast<const char*>(values.data()), bytes);
}

// The fluid fields phi, p (scalars) and u (vector) as a .vti document.
std::string image_data_vti(const fluid::Box& box, const fluid::Fields& f);

struct SeriesEntry {
  double time;
  std::string file;
};
// series.pvd listing the snapshots as a time series.
std::string collection_pvd(const std::vector<SeriesEntry>& entries);

}  // namespace io
