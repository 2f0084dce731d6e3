#include "app/progress.hpp"

#include <unistd.h>

namespace app {

bool stderr_is_terminal() {
  return isatty(STDERR_FILENO) == 1;
}

Progress::Progress(bool enabled, long first_step, long total_steps, double nodes)
    : enabled_(enabled),
      first_(first_step),
      total_(total_steps),
      nodes_(nodes),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void Progress::update(long step) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (step < total_ && now - last_ < std::chrono::milliseconds(250)) return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double done = double(step - first_);  // since this run (or restart) began
  const double mlups = elapsed > 0 ? nodes_ * done / elapsed / 1e6 : 0.0;
  const double left = done > 0 ? elapsed * double(total_ - step) / done : 0.0;
  std::fprintf(stderr, "\r  step %ld/%ld  %5.1f%%  %7.2f MLUPS  %6.0f s left   ", step, total_,
               100.0 * double(step) / double(total_), mlups, left);
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::finish() {
  if (enabled_ && drawn_) std::fprintf(stderr, "\n");
}

}  // namespace app
