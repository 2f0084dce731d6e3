#include "io/csv.hpp"

#include <charconv>

#include "fluid/analytic.hpp"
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

std::string profile_csv(const fluid::Box& box, const fluid::Fields& f, char axis, int x, double cy,
                        double cz) {
  std::vector<double> cols[5];
  const std::vector<double>* fields[5] = {&f.ux, &f.uy, &f.uz, &f.p, &f.phi};
  for (int k = 0; k < 5; ++k)
    cols[k] = fluid::line_through(box, *fields[k], x, cy, cz, axis);
  std::string s = std::string(1, axis) + ",ux,uy,uz,p,phi\n";
  for (std::size_t j = 0; j < cols[0].size(); ++j)
    s += csv_row({double(j), cols[0][j], cols[1][j], cols[2][j], cols[3][j], cols[4][j]});
  return s;
}

}  // namespace io
