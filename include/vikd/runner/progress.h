// A one-line progress display for long runs (vikd_run, vikd_simulate): percent done, real-time
// factor so far and ETA, redrawn in place with '\r'.
//
// A redrawn line only makes sense on a terminal; in a log file every redraw is noise. The
// library cannot tell whether an std::ostream is a terminal, so the caller decides:
// ProgressMode::kAuto is resolved by the program (ResolveProgressMode with the stream's file
// descriptor), and the library draws only for kOn.
//
//   ProgressLine line(&std::cerr, "[seq] FG-IK:", ProgressLine::Options{});
//   for (...) line.Update(fraction, sequence_seconds_done);
//   line.Clear();  // before printing the run's result
#pragma once

#include <functional>
#include <iosfwd>
#include <string>

namespace vikd {

enum class ProgressMode { kAuto, kOn, kOff };

/// "auto", "on" or "off" (the --progress flag); false for anything else.
bool ParseProgressMode(const std::string& text, ProgressMode* mode);

/// kAuto becomes kOn when `fd` is a terminal (isatty), else kOff; kOn and kOff stay.
ProgressMode ResolveProgressMode(ProgressMode mode, int fd);

/// What one progress line shows.
struct ProgressSnapshot {
  double fraction = 0.0;    // of the work done, clamped to [0, 1]
  double elapsed_s = 0.0;   // wall time since the start
  double sequence_s = 0.0;  // sequence (data) time processed so far; < 0: no real-time factor
  int runs_done = -1;       // with runs_total > 0: the aggregate line of parallel runs
  int runs_total = -1;
};

/// A duration as "m:ss", or "h:mm:ss" from one hour; "--:--" when not finite or negative.
std::string FormatDuration(double seconds);

/// `label` then "[3/12 runs] " (aggregate only), " 42 %", "12.3x real time" and "ETA 0:35".
/// The ETA extrapolates the elapsed time by the fraction left ("--:--" before 0.1 %); the
/// real-time factor is sequence_s / elapsed_s ("--" until some sequence time is processed).
std::string RenderProgressLine(const std::string& label, const ProgressSnapshot& snapshot);

/// Draws RenderProgressLine in place on a stream, at most every `min_interval_s` (and always
/// for the first and the final update). Not thread-safe: parallel callers serialize.
class ProgressLine {
 public:
  using Clock = std::function<double()>;  // monotonic seconds
  struct Options {
    bool enabled = true;          // false: writes nothing at all
    double min_interval_s = 0.2;  // redraws more often are skipped
    Clock clock;                  // empty: std::chrono::steady_clock
  };

  ProgressLine(std::ostream* out, std::string label, Options options);
  ~ProgressLine();  // clears a drawn line
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  bool enabled() const { return options_.enabled; }
  /// Seconds since construction (or the last Restart) on the line's clock.
  double Elapsed() const;
  void Restart();
  void set_label(std::string label) { label_ = std::move(label); }

  /// Redraws with `fraction` done and `sequence_s` of data processed (see ProgressSnapshot).
  void Update(double fraction, double sequence_s);
  /// As Update, for the aggregate line of parallel runs.
  void UpdateRuns(int runs_done, int runs_total, double fraction, double sequence_s);
  /// Erases the drawn line (so that a log line can be printed in its place); the next update
  /// draws again.
  void Clear();

 private:
  void Draw(const ProgressSnapshot& snapshot);
  double Now() const;

  std::ostream* out_;
  std::string label_;
  Options options_;
  double start_s_ = 0.0;
  double last_draw_s_ = -1.0;
  size_t drawn_width_ = 0;  // characters on the line now (0: nothing drawn)
};

}  // namespace vikd
