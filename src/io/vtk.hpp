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

// The fluid fields phi, p (scalars) and u (vector) as a .vti document, and "membrane" (1 at the
// nodes flagged as membrane, 0 elsewhere) when membrane_nodes is not empty.
std::string image_data_vti(const fluid::Box& box, const fluid::Fields& f,
                           std::span<const std::size_t> membrane_nodes = {});

struct SeriesEntry {
  double time;
  std::string file;
  int part = 0;  // several files of one time step: the fluid (0) and the cells (1)
};
// series.pvd listing the snapshots as a time series.
std::string collection_pvd(const std::vector<SeriesEntry>& entries);

}  // namespace io
