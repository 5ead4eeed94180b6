#include "vikd/runner/progress.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

namespace vikd {
namespace {

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

bool ParseProgressMode(const std::string& text, ProgressMode* mode) {
  if (text == "auto") {
    *mode = ProgressMode::kAuto;
  } else if (text == "on") {
    *mode = ProgressMode::kOn;
  } else if (text == "off") {
    *mode = ProgressMode::kOff;
  } else {
    return false;
  }
  return true;
}

ProgressMode ResolveProgressMode(ProgressMode mode, int fd) {
  if (mode != ProgressMode::kAuto) return mode;
  return ::isatty(fd) == 1 ? ProgressMode::kOn : ProgressMode::kOff;
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) return "--:--";
  const long long s = std::llround(seconds);
  char text[48];
  if (s >= 3600) {
    std::snprintf(text, sizeof(text), "%lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
  } else {
    std::snprintf(text, sizeof(text), "%lld:%02lld", s / 60, s % 60);
  }
  return text;
}

std::string RenderProgressLine(const std::string& label, const ProgressSnapshot& snapshot) {
  const double f = std::isfinite(snapshot.fraction) ? std::clamp(snapshot.fraction, 0.0, 1.0) : 0;
  std::string line = label;
  char part[96];
  if (snapshot.runs_total > 0) {
    std::snprintf(part, sizeof(part), " [%d/%d runs]", snapshot.runs_done, snapshot.runs_total);
    line += part;
  }
  std::snprintf(part, sizeof(part), " %3d %%", static_cast<int>(std::floor(100.0 * f)));
  line += part;
  if (snapshot.sequence_s >= 0.0) {
    // Nothing processed yet: a factor of 0 would read as a stall.
    if (snapshot.elapsed_s > 1e-6 && snapshot.sequence_s > 0.0) {
      // Three digits, without the exponent %g would give fast filters (1000x and more).
      const double rtf = snapshot.sequence_s / snapshot.elapsed_s;
      std::snprintf(part, sizeof(part), rtf < 1000 ? "  %.3gx real time" : "  %.0fx real time",
                    rtf);
      line += part;
    } else {
      line += "  --x real time";
    }
  }
  // Before 0.1 % the extrapolation is mostly start-up cost.
  const double eta = f >= 1e-3 ? snapshot.elapsed_s * (1.0 - f) / f : -1.0;
  line += "  ETA " + FormatDuration(eta);
  return line;
}

ProgressLine::ProgressLine(std::ostream* out, std::string label, Options options)
    : out_(out), label_(std::move(label)), options_(std::move(options)) {
  if (!options_.clock) options_.clock = SteadySeconds;
  start_s_ = Now();
}

ProgressLine::~ProgressLine() { Clear(); }

double ProgressLine::Now() const { return options_.clock(); }

double ProgressLine::Elapsed() const { return Now() - start_s_; }

void ProgressLine::Restart() {
  start_s_ = Now();
  last_draw_s_ = -1.0;
}

void ProgressLine::Update(double fraction, double sequence_s) {
  ProgressSnapshot s;
  s.fraction = fraction;
  s.sequence_s = sequence_s;
  Draw(s);
}

void ProgressLine::UpdateRuns(int runs_done, int runs_total, double fraction, double sequence_s) {
  ProgressSnapshot s;
  s.fraction = fraction;
  s.sequence_s = sequence_s;
  s.runs_done = runs_done;
  s.runs_total = runs_total;
  Draw(s);
}

void ProgressLine::Draw(const ProgressSnapshot& snapshot) {
  if (!options_.enabled || out_ == nullptr) return;
  const double now = Now();
  const bool first = last_draw_s_ < 0.0;
  if (!first && snapshot.fraction < 1.0 && now - last_draw_s_ < options_.min_interval_s) return;
  last_draw_s_ = now;
  ProgressSnapshot s = snapshot;
  s.elapsed_s = now - start_s_;
  const std::string line = RenderProgressLine(label_, s);
  // Pad over the rest of a longer previous line, which '\r' alone would leave visible.
  const size_t pad = drawn_width_ > line.size() ? drawn_width_ - line.size() : 0;
  *out_ << '\r' << line << std::string(pad, ' ') << std::flush;
  drawn_width_ = line.size() + pad;
}

void ProgressLine::Clear() {
  if (!options_.enabled || out_ == nullptr || drawn_width_ == 0) return;
  *out_ << '\r' << std::string(drawn_width_, ' ') << '\r' << std::flush;
  drawn_width_ = 0;
  last_draw_s_ = -1.0;
}

}  // namespace vikd
