#include "app/sweep.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string_view>
#include <thread>

#include "app/simulation.hpp"
#include "io/case.hpp"
#include "io/csv.hpp"
#include "io/files.hpp"

extern char** environ;

namespace app {

namespace fs = std::filesystem;

SweepParam parse_param(const std::string& text) {
  const auto bad = [&](const std::string& why) {
    return io::InputError("option --param '" + text + "': " + why +
                          " (allowed: KEY=V1,V2,... with a dotted case key and TOML values)");
  };
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) throw bad("no KEY=");
  SweepParam p{text.substr(0, eq), {}};
  std::string current;
  int depth = 0;
  bool quoted = false;
  for (char ch : text.substr(eq + 1)) {
    if (ch == '"') quoted = !quoted;
    if (!quoted && (ch == '[' || ch == '{')) ++depth;
    if (!quoted && (ch == ']' || ch == '}')) --depth;
    if (ch == ',' && depth == 0 && !quoted) {
      p.values.push_back(current);
      current.clear();
    } else {
      current += ch;
    }
  }
  p.values.push_back(current);
  for (const std::string& v : p.values)
    if (v.find_first_not_of(' ') == std::string::npos) throw bad("an empty value");
  for (std::size_t i = 0; i < p.values.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (p.values[i] == p.values[j]) throw bad("the value '" + p.values[i] + "' twice");
  return p;
}

std::string run_folder(const std::string& key, const std::string& value) {
  std::string name = key + "=" + value;
  for (char& ch : name)
    if (ch == '/' || ch == '\\' || ch == ' ' || ch == '"' || ch == '\'' || ch == ',' ||
        ch == '[' || ch == ']' || ch == '{' || ch == '}' || ch == ':' || ch == '*' || ch == '?')
      ch = '_';
  return name;
}

namespace {

struct Run {
  std::string value;
  fs::path dir;
  io::Case c;
  std::vector<std::string> argv;
  pid_t pid = -1;
  int exit_code = -1;
  bool skipped = false;
  std::chrono::steady_clock::time_point started;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A completed run of this very case is in its folder already.
bool finished_before(const Run& r) {
  const fs::path summary = r.dir / "summary.json";
  if (!fs::exists(summary) || !fs::exists(r.dir / "case.toml")) return false;
  try {
    const nlohmann::json s = nlohmann::json::parse(read_text(summary));
    if (s.value("status", "") != "completed") return false;
    const io::Case saved = io::parse_case(read_text(r.dir / "case.toml"), "case.toml");
    return same_physics(saved, r.c) && saved.run.steps == r.c.run.steps;
  } catch (const std::exception&) {
    return false;
  }
}

// The environment of a sweep's run: this process's, less what an MPI launcher (mpirun, Open MPI's
// PMIx, Slurm's and MPICH's PMI) sets for its own ranks, which parallel::Session reads to start
// MPI. A sweep started under `mpirun -np 1` passed them on, and each run took itself for a rank
// of that job, failed in MPI_Init and left the sweep waiting; without them a run starts as a
// process of its own, as from a shell. (The user's own OMPI_MCA_ settings and
// OMPI_ALLOW_RUN_AS_ROOT* stay.)
bool set_by_mpi_launcher(std::string_view var) {
  const auto starts = [&](std::string_view p) { return var.substr(0, p.size()) == p; };
  if (starts("PMIX_") || starts("PMI_")) return true;  // PMI_: Slurm's srun, MPICH's Hydra
  if (starts("OMPI_ALLOW_RUN_AS_ROOT")) return false;
  if (starts("OMPI_MCA_"))
    return starts("OMPI_MCA_orte_") || starts("OMPI_MCA_ess") || starts("OMPI_MCA_pmix") ||
           starts("OMPI_MCA_initial_wdir") || starts("OMPI_MCA_shmem_RUNTIME_QUERY_hint");
  return starts("OMPI_");
}
std::vector<char*> run_environment() {
  std::vector<char*> env;
  for (char** e = environ; *e != nullptr; ++e)
    if (!set_by_mpi_launcher(*e)) env.push_back(*e);
  env.push_back(nullptr);
  return env;
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<char*> argv;
  for (const std::string& a : args)
    argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  std::vector<char*> env = run_environment();
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), env.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw io::OutputError("cannot start '" + args[0] + "' for a sweep run");
  return pid;
}

std::string last_line(const fs::path& p) {
  std::ifstream in(p);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s)
    q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

std::string number(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_number()) return "";
  return io::format_number(j[key].get<double>());
}

// sweep.csv: one row per run, in the order of the values.
std::string sweep_csv(const std::string& key, const std::vector<Run>& runs) {
  static const char* const run_keys[] = {"steps_done", "t_star", "wall_time_s", "mlups",
                                         "u_max_poiseuille", "u_centerline", "flow_rate",
                                         "similarity_factor"};
  static const char* const cell_keys[] = {
      "final_gamma", "max_gamma", "final_ux", "max_ux", "final_ux_over_u_max",
      "re",          "capillary_number", "volume_drift", "area_drift"};
  std::vector<nlohmann::json> summaries;
  std::size_t cells = 0;
  for (const Run& r : runs) {
    nlohmann::json s;
    try {
      if (fs::exists(r.dir / "summary.json")) s = nlohmann::json::parse(read_text(r.dir / "summary.json"));
    } catch (const std::exception&) {
    }
    if (s.contains("cells")) cells = std::max(cells, s["cells"].size());
    summaries.push_back(s);
  }
  std::string out = "param,value,folder,status,exit_code";
  for (const char* k : run_keys)
    out += std::string(",") + k;
  for (std::size_t c = 0; c < cells; ++c)
    for (const char* k : cell_keys)
      out += ",cell" + std::to_string(c) + "_" + k;
  out += "\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const nlohmann::json& s = summaries[i];
    const Run& r = runs[i];
    const std::string status = s.contains("status") ? s["status"].get<std::string>() : "failed";
    out += csv_field(key) + "," + csv_field(r.value) + "," + csv_field(r.dir.filename().string()) +
           "," + status + "," + (r.skipped ? "0" : std::to_string(r.exit_code));
    for (const char* k : run_keys) {
      out += ',';
      out += number(s, k);
    }
    for (std::size_t c = 0; c < cells; ++c) {
      const nlohmann::json cell =
          s.contains("cells") && c < s["cells"].size() ? s["cells"][c] : nlohmann::json::object();
      for (const char* k : cell_keys) {
        out += ',';
        out += number(cell, k);
      }
    }
    out += "\n";
  }
  return out;
}

}  // namespace

int run_sweep(const SweepOptions& o, std::ostream& out, std::ostream& err) {
  const SweepParam p = parse_param(o.param);
  if (o.jobs < 1) throw io::InputError("option --jobs " + std::to_string(o.jobs) + ": allowed is 1 or more");
  std::vector<std::string> common = o.sets;
  if (o.steps >= 0) common.push_back("run.steps=" + std::to_string(o.steps));
  const io::Case base = io::load_case(o.case_file, common);
  const fs::path dir = o.out.empty() ? fs::path(base.output.directory) : fs::path(o.out);
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const int total_threads = o.threads > 0 ? o.threads : int(cores);
  const int threads = std::max(1, total_threads / o.jobs);
  const std::string exe = fs::read_symlink("/proc/self/exe").string();

  // Every run's case is checked before anything is written or started.
  std::vector<Run> runs;
  for (const std::string& v : p.values) {
    Run r;
    r.value = v;
    r.dir = dir / run_folder(p.key, v);
    std::vector<std::string> sets = common;
    sets.push_back(p.key + "=" + v);
    try {
      r.c = io::load_case(o.case_file, sets);
    } catch (const io::InputError& e) {
      throw io::InputError("option --param value '" + v + "': " + e.what());
    }
    r.c.output.directory = r.dir.string();
    r.c.run.threads = threads;
    r.argv = {exe, "run", o.case_file};
    for (const std::string& s : sets) {
      r.argv.push_back("--set");
      r.argv.push_back(s);
    }
    r.argv.insert(r.argv.end(), {"--out", r.dir.string(), "--threads", std::to_string(threads),
                                 "--quiet"});
    runs.push_back(std::move(r));
  }
  io::ensure_directory(dir);
  out << "rbcflow sweep: " << runs.size() << " runs of " << p.key << " into " << dir.string()
      << ", " << o.jobs << " at once, " << threads << " thread" << (threads == 1 ? "" : "s")
      << " each\n";

  std::size_t next = 0, running = 0;
  std::map<pid_t, std::size_t> by_pid;
  const auto label = [&](std::size_t i) {
    return "  run " + std::to_string(i + 1) + "/" + std::to_string(runs.size()) + " " +
           runs[i].dir.filename().string() + ": ";
  };
  while (next < runs.size() || running > 0) {
    while (next < runs.size() && running < std::size_t(o.jobs)) {
      Run& r = runs[next];
      if (finished_before(r)) {
        r.skipped = true;
        r.exit_code = 0;
        out << label(next) << "completed before, skipped\n";
      } else {
        fs::create_directories(r.dir);
        r.started = std::chrono::steady_clock::now();
        r.pid = spawn(r.argv, r.dir / "run.log");
        by_pid[r.pid] = next;
        ++running;
        out << label(next) << "started\n" << std::flush;
      }
      ++next;
    }
    if (running == 0) continue;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) break;
    const auto it = by_pid.find(pid);
    if (it == by_pid.end()) continue;
    Run& r = runs[it->second];
    --running;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - r.started).count();
    if (r.exit_code == 0) {
      out << label(it->second) << "completed in " << io::format_number(std::round(s * 10) / 10)
          << " s\n";
    } else {
      out << label(it->second) << "FAILED (exit " << r.exit_code
          << "): " << last_line(r.dir / "run.log") << "\n";
    }
    out << std::flush;
  }
  io::write_file_atomic(dir / "sweep.csv", sweep_csv(p.key, runs));
  std::size_t failed = 0;
  for (const Run& r : runs)
    failed += r.exit_code != 0 ? 1 : 0;
  out << "  sweep.csv: " << runs.size() - failed << " completed, " << failed << " failed\n";
  if (failed > 0) {
    err << "rbcflow: sweep: " << failed << " of " << runs.size()
        << " runs failed (see run.log in their folders); the others are kept\n";
  }
  return failed > 0 ? 1 : 0;
}

}  // namespace app
