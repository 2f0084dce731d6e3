#pragma once
// Test helper: run the command line in-process and keep its exit code and output.
#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli.hpp"

namespace cli_test {

struct Result {
  int code;
  std::string out, err;
};

inline Result cli(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int code = app::run_cli(args, out, err);
  return {code, out.str(), err.str()};
}

inline std::size_t lines(const std::string& s) {
  return std::size_t(std::count(s.begin(), s.end(), '\n'));
}

// An empty scratch folder under the system's temporary directory.
inline std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() / ("rbcflow_test_" + name);
  std::filesystem::remove_all(p);
  return p;
}

}  // namespace cli_test
