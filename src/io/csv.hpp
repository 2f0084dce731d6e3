#pragma once
// CSV output: numbers written so that they round-trip a double.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fluid/grid.hpp"

namespace io {

// Shortest decimal text that reads back as the same double; whole numbers below 1e15 as integers.
std::string format_number(double v);
std::string csv_row(const std::vector<double>& values);

// An append-only table (timeseries.csv): the header is written once, each row is flushed.
class CsvAppender {
 public:
  CsvAppender(const std::filesystem::path& path, const std::vector<std::string>& columns);
  // Continues the table of a restarted run: keeps the header and the rows whose first column (the
  // step) is <= last_step, drops the later ones (written after the checkpoint), then appends.
  // A missing file starts afresh. Throws OutputError if the header is not `columns`.
  static CsvAppender resume(const std::filesystem::path& path,
                            const std::vector<std::string>& columns, double last_step);
  void row(const std::vector<double>& values);

 private:
  explicit CsvAppender(const std::filesystem::path& path);
  std::filesystem::path path_;
  std::ofstream out_;
};

// Velocity, pressure and phi along y (axis = 'y') or z through (x, cy, cz), the line through the
// pipe axis or the box centre, linearly interpolated across the other axis when (cy, cz) lies
// between nodes. Columns: coordinate, ux, uy, uz, p, phi.
std::string profile_csv(const fluid::Box& box, const fluid::Fields& f, char axis, int x, double cy,
                        double cz);

}  // namespace io
