// The progress line of vikd_run / vikd_simulate: what it renders for given inputs, and that it
// redraws in place, throttled by its clock, and writes nothing when disabled.
#include "vikd/runner/progress.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>

namespace vikd {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(FormatDuration, MinutesSecondsAndHours) {
  EXPECT_EQ(FormatDuration(0), "0:00");
  EXPECT_EQ(FormatDuration(35.4), "0:35");
  EXPECT_EQ(FormatDuration(125), "2:05");
  EXPECT_EQ(FormatDuration(3600 + 2 * 60 + 3), "1:02:03");
  EXPECT_EQ(FormatDuration(-1), "--:--");
  EXPECT_EQ(FormatDuration(std::numeric_limits<double>::infinity()), "--:--");
}

TEST(RenderProgressLine, PercentRealTimeFactorAndEta) {
  ProgressSnapshot s;
  s.fraction = 0.25;
  s.elapsed_s = 10.0;    // a quarter in 10 s: 30 s left
  s.sequence_s = 120.0;  // of data in those 10 s: 12x real time
  EXPECT_EQ(RenderProgressLine("[seq] FG-IK:", s), "[seq] FG-IK:  25 %  12x real time  ETA 0:30");
  s.fraction = 0.999;
  s.elapsed_s = 3600.0;
  s.sequence_s = 1800.0;
  EXPECT_EQ(RenderProgressLine("x", s), "x  99 %  0.5x real time  ETA 0:04");
}

TEST(RenderProgressLine, NoEtaAtTheStartAndClampedFractions) {
  ProgressSnapshot s;
  s.fraction = 0.0;
  s.elapsed_s = 0.0;
  s.sequence_s = 0.0;
  EXPECT_EQ(RenderProgressLine("x", s), "x   0 %  --x real time  ETA --:--");
  s.fraction = 1.7;
  s.elapsed_s = 4.0;
  s.sequence_s = -1.0;  // no real-time factor
  EXPECT_EQ(RenderProgressLine("x", s), "x 100 %  ETA 0:00");
  s.fraction = std::nan("");
  EXPECT_THAT(RenderProgressLine("x", s), HasSubstr("   0 %"));
}

TEST(RenderProgressLine, AggregateLineOfParallelRuns) {
  ProgressSnapshot s;
  s.fraction = 0.5;
  s.elapsed_s = 90.0;
  s.sequence_s = 3600.0;
  s.runs_done = 3;
  s.runs_total = 12;
  EXPECT_EQ(RenderProgressLine("vikd_run:", s),
            "vikd_run: [3/12 runs]  50 %  40x real time  ETA 1:30");
}

// A clock the test moves by hand.
struct FakeClock {
  double now = 100.0;
  ProgressLine::Clock Fn() {
    return [this] { return now; };
  }
};

TEST(ProgressLine, RedrawsInPlaceThrottledByTheClock) {
  FakeClock clock;
  std::ostringstream out;
  ProgressLine::Options o;
  o.clock = clock.Fn();
  o.min_interval_s = 0.5;
  ProgressLine line(&out, "run:", o);
  clock.now += 2.0;
  line.Update(0.1, 4.0);
  EXPECT_EQ(out.str(), "\rrun:  10 %  2x real time  ETA 0:18");
  clock.now += 0.1;
  line.Update(0.2, 8.0);  // within 0.5 s of the last draw: skipped
  EXPECT_EQ(out.str(), "\rrun:  10 %  2x real time  ETA 0:18");
  clock.now += 0.5;
  out.str("");
  line.Update(0.5, 20.0);
  EXPECT_EQ(out.str(), "\rrun:  50 %  7.69x real time  ETA 0:03");
  out.str("");
  line.Update(1.0, 40.0);  // the final update is always drawn
  EXPECT_THAT(out.str(), HasSubstr("100 %"));
  out.str("");
  line.Clear();
  const std::string cleared = out.str();
  EXPECT_EQ(cleared.front(), '\r');
  EXPECT_EQ(cleared.back(), '\r');
  EXPECT_EQ(cleared.find_first_not_of(" \r"), std::string::npos);
  out.str("");
  line.Clear();  // nothing drawn: nothing to clear
  EXPECT_EQ(out.str(), "");
}

TEST(ProgressLine, PadsOverALongerPreviousLine) {
  FakeClock clock;
  std::ostringstream out;
  ProgressLine::Options o;
  o.clock = clock.Fn();
  o.min_interval_s = 0.0;
  ProgressLine line(&out, "run:", o);
  clock.now += 1.0;
  line.Update(0.5, 12345.0);  // "12345x real time"
  const size_t first = out.str().size();
  out.str("");
  clock.now += 1.0;
  line.Update(0.6, 1.0);  // shorter text
  EXPECT_EQ(out.str().size(), first);
  EXPECT_THAT(out.str(), Not(HasSubstr("12345")));
}

TEST(ProgressLine, DisabledWritesNothing) {
  FakeClock clock;
  std::ostringstream out;
  ProgressLine::Options o;
  o.enabled = false;
  o.clock = clock.Fn();
  {
    ProgressLine line(&out, "run:", o);
    line.Update(0.5, 1.0);
    line.UpdateRuns(1, 2, 0.5, 1.0);
    line.Clear();
  }
  EXPECT_EQ(out.str(), "");
}

TEST(ProgressMode, ParseAndResolve) {
  ProgressMode m = ProgressMode::kOff;
  EXPECT_TRUE(ParseProgressMode("auto", &m));
  EXPECT_EQ(m, ProgressMode::kAuto);
  EXPECT_TRUE(ParseProgressMode("on", &m));
  EXPECT_EQ(m, ProgressMode::kOn);
  EXPECT_TRUE(ParseProgressMode("off", &m));
  EXPECT_EQ(m, ProgressMode::kOff);
  EXPECT_FALSE(ParseProgressMode("yes", &m));
  EXPECT_EQ(ResolveProgressMode(ProgressMode::kOn, -1), ProgressMode::kOn);
  EXPECT_EQ(ResolveProgressMode(ProgressMode::kOff, -1), ProgressMode::kOff);
  EXPECT_EQ(ResolveProgressMode(ProgressMode::kAuto, -1), ProgressMode::kOff);  // not a tty
}

}  // namespace
}  // namespace vikd
