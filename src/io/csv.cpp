#include "io/csv.hpp"

#include <charconv>

#include "io/files.hpp"

namespace io {

std::string format_number(double v) {
  char buf[32];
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

CsvAppender::CsvAppender(const std::filesystem::path& path, const std::vector<std::string>& columns)
    : path_(path), out_(path, std::ios::trunc) {
  std::string header;
  for (std::size_t i = 0; i < columns.size(); ++i)
    header += (i ? "," : "") + columns[i];
  out_ << header << '\n' << std::flush;
  if (!out_) throw OutputError("cannot write '" + path_.string() + "'");
}

void CsvAppender::row(const std::vector<double>& values) {
  out_ << csv_row(values) << std::flush;
  if (!out_) throw OutputError("cannot write '" + path_.string() + "'");
}

std::string profile_csv(const fluid::Box& box, const fluid::Fields& f, char axis, int x, int y0,
                        int z0) {
  std::string s = std::string(1, axis) + ",ux,uy,uz,p,phi\n";
  const int n = axis == 'y' ? box.ny : box.nz;
  for (int j = 0; j < n; ++j) {
    const std::size_t m = axis == 'y' ? box.index(x, j, z0) : box.index(x, y0, j);
    s += csv_row({double(j), f.ux[m], f.uy[m], f.uz[m], f.p[m], f.phi[m]});
  }
  return s;
}

}  // namespace io
