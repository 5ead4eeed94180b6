#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "vikd/rosbag/importer.h"

namespace vikd {
namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

// A redrawn line (\r) only makes sense on a terminal; in a log file it would be noise.
TerminalProgress::TerminalProgress(std::string label)
    : label_(std::move(label)), enabled_(::isatty(STDERR_FILENO) == 1), start_s_(NowSeconds()) {}

TerminalProgress::~TerminalProgress() { Finish(); }

void TerminalProgress::Update(double fraction) {
  if (!enabled_) return;
  const double now = NowSeconds();
  if (last_draw_s_ >= 0.0 && now - last_draw_s_ < 0.2 && fraction < 1.0) return;
  last_draw_s_ = now;
  fraction = std::clamp(fraction, 0.0, 1.0);
  const double elapsed = now - start_s_;
  char eta[32] = "--:--";
  if (fraction > 1e-3) {
    const int left = static_cast<int>(elapsed * (1.0 - fraction) / fraction + 0.5);
    std::snprintf(eta, sizeof(eta), "%d:%02d", left / 60, left % 60);
  }
  std::fprintf(stderr, "\r%s %5.1f %% of bag time, ETA %s   ", label_.c_str(), 100.0 * fraction,
               eta);
  std::fflush(stderr);
  drawn_ = true;
}

void TerminalProgress::Finish() {
  if (drawn_) std::fprintf(stderr, "\n");
  drawn_ = false;
}

std::function<void(double)> TerminalProgress::Callback() {
  return [this](double fraction) { Update(fraction); };
}

}  // namespace vikd
