#pragma once
// The progress line on a terminal: step, per cent done, MLUPS and time left.
#include <chrono>
#include <cstdio>

namespace app {

class Progress {
 public:
  // enabled: only when stderr is a terminal and the run is not --quiet.
  // first_step: where this run (or restart) begins.
  Progress(bool enabled, long first_step, long total_steps, double nodes);
  void update(long step);  // redraws at most a few times a second
  void finish();

 private:
  bool enabled_;
  long first_, total_;
  double nodes_;
  std::chrono::steady_clock::time_point start_, last_;
  bool drawn_ = false;
};

bool stderr_is_terminal();

}  // namespace app
