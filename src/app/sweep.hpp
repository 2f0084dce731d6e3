#pragma once
// rbcflow sweep (interface.md): one run of a case per value of one key, each in its own
// sub-folder, run as child processes of this executable (`rbcflow run`), a few at once, and
// DIR/sweep.csv with one summary row per run.
#include <iosfwd>
#include <string>
#include <vector>

namespace app {

struct SweepOptions {
  std::string case_file;
  std::string param;              // KEY=V1,V2,...
  std::vector<std::string> sets;  // --set KEY=VALUE for every run
  std::string out;                // default: the case's output.directory
  int jobs = 1;                   // runs at once
  int threads = 0;                // all of them together (0: every core), divided among the jobs
  long steps = -1;                // --steps for every run
};

// The key and its values of --param KEY=V1,V2,... (values as TOML, split at top-level commas,
// so that [1.0,2.0] stays one value). Throws io::InputError naming the option.
struct SweepParam {
  std::string key;
  std::vector<std::string> values;
};
SweepParam parse_param(const std::string& text);

// The sub-folder of one run: KEY=VALUE with the characters a file name cannot hold replaced.
std::string run_folder(const std::string& key, const std::string& value);

// Every run is checked before any is started (bad input: io::InputError, exit 2). Runs whose
// folder holds a summary.json of a completed run with the same case are skipped. Returns 0 if
// every run completed, 1 if one failed (the others are kept and reported).
int run_sweep(const SweepOptions& o, std::ostream& out, std::ostream& err);

}  // namespace app
