#include "io/csv.hpp"

#include <charconv>
#include <cmath>

#include "fluid/analytic.hpp"
#include "io/files.hpp"

namespace io {

std::string format_number(double v) {
  char buf[32];
  // Whole numbers as integers: a step of 100000 is "100000", not the shorter "1e+05" that
  // int() or awk would not read as the step (0 and -0 keep their sign through to_chars).
  if (v != 0 && std::abs(v) < 1e15 && v == std::trunc(v)) {
    const auto res = std::to_chars(buf, buf + sizeof buf, static_cast<long long>(v));
    return std::string(buf, res.ptr);
  }
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

std::string csv_row(const std::vector<double>& values) {
  std::string s;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) s += ',';
    s += format_number(values[i]);
  }
  s += '\n';
  return s;
}

namespace {

std::string header_of(const std::vector<std::string>& columns) {
  std::string header;
  for (std::size_t i = 0; i < columns.size(); ++i)
    header += (i ? "," : "") + columns[i];
  return header;
}

}  // namespace

CsvAppender::CsvAppender(const std::filesystem::path& path, const std::vector<std::string>& columns)
    : path_(path), out_(path, std::ios::trunc) {
  out_ << header_of(columns) << '\n' << std::flush;
  if (!out_) throw OutputError("cannot write '" + path_.string() + "'");
}

CsvAppender::CsvAppender(const std::filesystem::path& path)
    : path_(path), out_(path, std::ios::app) {
  if (!out_) throw OutputError("cannot write '" + path_.string() + "'");
}

CsvAppender CsvAppender::resume(const std::filesystem::path& path,
                                const std::vector<std::string>& columns, double last_step) {
  if (!std::filesystem::exists(path)) return CsvAppender(path, columns);
  const std::string text = read_file(path);
  const std::string header = header_of(columns);
  std::string kept;
  std::size_t pos = 0;
  bool first = true;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) break;  // a row cut short by a crash is dropped
    const std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    if (first) {
      if (line != header) {
        throw OutputError("cannot continue '" + path.string() +
                          "': its header is not the one of this case");
      }
      first = false;
    } else {
      double step = 0;
      std::from_chars(line.data(), line.data() + line.size(), step);
      if (step > last_step) break;
    }
    kept += line + '\n';
  }
  if (first) kept = header + '\n';
  write_file_atomic(path, kept);
  return CsvAppender(path);
}

void CsvAppender::row(const std::vector<double>& values) {
  out_ << csv_row(values) << std::flush;
  if (!out_) throw OutputError("cannot write '" + path_.string() + "'");
}

std::string profile_csv(const fluid::Box& box, const fluid::Fields& f, char axis, int x, double cy,
                        double cz) {
  std::vector<double> cols[5];
  const fluid::Field* fields[5] = {&f.ux, &f.uy, &f.uz, &f.p, &f.phi};
  for (int k = 0; k < 5; ++k)
    cols[k] = fluid::line_through(box, *fields[k], x, cy, cz, axis);
  std::string s = std::string(1, axis) + ",ux,uy,uz,p,phi\n";
  for (std::size_t j = 0; j < cols[0].size(); ++j)
    s += csv_row({double(j), cols[0][j], cols[1][j], cols[2][j], cols[3][j], cols[4][j]});
  return s;
}

}  // namespace io
