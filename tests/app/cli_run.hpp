#pragma once
// Test helper: run the command line in-process and keep its exit code and output.
#include <algorithm>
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

}  // namespace cli_test
