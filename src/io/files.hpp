#pragma once
// Output files are written to a temporary name and renamed, so a crash never leaves a
// truncated file in place of a good one.
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace io {

// An input/output failure while running (exit code 1).
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void write_file_atomic(const std::filesystem::path& path, std::string_view content);
// Creates the directory (and parents); throws OutputError naming it on failure.
void ensure_directory(const std::filesystem::path& dir);
std::string read_file(const std::filesystem::path& path);  // throws OutputError

}  // namespace io
