#include "vikd/runner/soak.h"

#include <glog/logging.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "vikd/core/error.h"
#include "vikd/core/quantiles.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/io/csv.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using Json = evaluation::Json;
using evaluation::JsonNumber;

double Mib(double bytes) { return bytes / (1024.0 * 1024.0); }

// Bytes of what the run keeps by design (see SoakResult::outputs_bytes).
double OutputBytes(const RunResult& r) {
  return static_cast<double>((r.final_I.size() + r.online_I.size()) * sizeof(NavState) +
                             r.high_rate_G.size() * sizeof(PoseSample) +
                             r.displacement_records.size() * sizeof(DisplacementRecord) +
                             r.statistics.update_ms.size() * (sizeof(double) + sizeof(Timestamp)));
}

// The verdicts of a finished run: growth of the in-run samples against the reference sample
// (net of the kept outputs), p99 against the first bucket.
void Judge(const SoakOptions& options, SoakResult* r) {
  const SoakMemorySample* ref = nullptr;
  for (const SoakMemorySample& m : r->memory) {
    if (m.sequence_s >= options.reference_s) {
      ref = &m;
      break;
    }
  }
  const SoakMemorySample& last = r->memory.back();
  r->outputs_bytes = OutputBytes(r->run);
  if (ref != nullptr && ref->rss_bytes > 0 && last.rss_bytes > 0 && r->duration_s > 0.0) {
    r->rss_reference_bytes = static_cast<double>(ref->rss_bytes);
    r->outputs_reference_bytes = r->outputs_bytes * ref->sequence_s / r->duration_s;
    const double grown = static_cast<double>(last.rss_bytes) - r->rss_reference_bytes;
    r->rss_growth_total = grown / r->rss_reference_bytes;
    r->rss_growth =
        (grown - (r->outputs_bytes - r->outputs_reference_bytes)) / r->rss_reference_bytes;
    r->memory_flat = r->rss_growth <= options.max_rss_growth;
  }
  if (r->buckets.size() >= 2 && r->buckets.front().p99_ms > 0.0) {
    double worst = 0.0;
    for (size_t i = 1; i < r->buckets.size(); ++i) worst = std::max(worst, r->buckets[i].p99_ms);
    r->p99_worst_ratio = worst / r->buckets.front().p99_ms;
    r->p99_ratio = r->buckets.back().p99_ms / r->buckets.front().p99_ms;
    r->p99_flat = r->p99_ratio <= options.max_p99_ratio;
  }
}

}  // namespace

bool SoakOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (!(memory_sample_s > 0.0)) return fail("memory_sample_s must be > 0");
  if (!(update_bucket_s > 0.0)) return fail("update_bucket_s must be > 0");
  if (!(reference_s >= 0.0)) return fail("reference_s must be >= 0");
  if (!(max_rss_growth >= 0.0)) return fail("max_rss_growth must be >= 0");
  if (!(max_p99_ratio >= 1.0)) return fail("max_p99_ratio must be >= 1");
  return true;
}

int64_t CurrentRssBytes() {
  std::ifstream statm("/proc/self/statm");
  int64_t size_pages = 0, resident_pages = 0;
  if (!(statm >> size_pages >> resident_pages)) return -1;
  return resident_pages * static_cast<int64_t>(sysconf(_SC_PAGESIZE));
}

std::vector<SoakUpdateBucket> BucketUpdateTimes(const std::vector<Timestamp>& t_ns,
                                                const std::vector<double>& update_ms,
                                                double bucket_s) {
  CHECK_EQ(t_ns.size(), update_ms.size());
  CHECK_GT(bucket_s, 0.0);
  std::vector<SoakUpdateBucket> out;
  if (t_ns.empty()) return out;
  const Timestamp t0 = t_ns.front();
  size_t i = 0;
  while (i < t_ns.size()) {
    const auto k = static_cast<int64_t>(std::floor(DeltaSeconds(t0, t_ns[i]) / bucket_s));
    std::vector<double> times;
    size_t j = i;
    for (; j < t_ns.size(); ++j) {
      if (static_cast<int64_t>(std::floor(DeltaSeconds(t0, t_ns[j]) / bucket_s)) != k) break;
      times.push_back(update_ms[j]);
    }
    SoakUpdateBucket b;
    b.start_s = static_cast<double>(k) * bucket_s;
    b.end_s = b.start_s + bucket_s;
    b.updates = static_cast<int64_t>(times.size());
    b.max_ms = *std::max_element(times.begin(), times.end());
    const Quantiles q = ComputeQuantiles(std::move(times));
    b.median_ms = q.median;
    b.p90_ms = q.p90;
    b.p99_ms = q.p99;
    out.push_back(b);
    i = j;
  }
  return out;
}

SoakResult RunSoak(const Sequence& sequence, const EstimatorConfig& config,
                   const SoakOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("", 0, "soak options", why);
  if (sequence.imu.size() < 2) throw InputError(sequence.dir, 0, "imu", "no IMU samples");
  const double total_s = DeltaSeconds(sequence.imu.front().t_ns, sequence.imu.back().t_ns);
  if (total_s < 2.0 * options.update_bucket_s) {
    throw InputError(sequence.dir, 0, "duration",
                     "a soak needs at least two update buckets of " +
                         std::to_string(options.update_bucket_s) + " s");
  }
  SoakResult result;
  const auto start = std::chrono::steady_clock::now();
  double next_sample_s = 0.0;
  auto sample = [&](double fraction) {
    const double fed_s = fraction * total_s;
    if (fed_s + 1e-9 < next_sample_s) return;
    next_sample_s += options.memory_sample_s *
                     (std::floor((fed_s - next_sample_s) / options.memory_sample_s) + 1);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    result.memory.push_back({fed_s, wall, CurrentRssBytes()});
  };
  result.run = RunEstimator(sequence, config, sample);
  result.rss_after_run_bytes = static_cast<double>(CurrentRssBytes());
  if (result.memory.empty()) throw InputError(sequence.dir, 0, "imu", "nothing was fed");
  const EstimatorStatistics& st = result.run.statistics;
  if (st.update_t_ns.size() == st.update_ms.size()) {
    result.buckets = BucketUpdateTimes(st.update_t_ns, st.update_ms, options.update_bucket_s);
  }
  result.duration_s = result.run.duration_s;
  result.processing_s = result.run.processing_s;
  Judge(options, &result);
  return result;
}

void WriteSoakReport(const SoakResult& r, const SoakOptions& options, const std::string& dir) {
  fs::create_directories(dir);
  Json j;
  j["options"] = {{"memory_sample_s", options.memory_sample_s},
                  {"update_bucket_s", options.update_bucket_s},
                  {"reference_s", options.reference_s},
                  {"max_rss_growth", options.max_rss_growth},
                  {"max_p99_ratio", options.max_p99_ratio}};
  j["duration_s"] = JsonNumber(r.duration_s);
  j["processing_s"] = JsonNumber(r.processing_s);
  j["rss_reference_mib"] = JsonNumber(Mib(r.rss_reference_bytes));
  j["rss_after_run_mib"] = JsonNumber(Mib(r.rss_after_run_bytes));
  j["outputs_mib"] = JsonNumber(Mib(r.outputs_bytes));
  j["outputs_reference_mib"] = JsonNumber(Mib(r.outputs_reference_bytes));
  j["rss_growth_total"] = JsonNumber(r.rss_growth_total);
  j["rss_growth"] = JsonNumber(r.rss_growth);
  j["p99_ratio"] = JsonNumber(r.p99_ratio);
  j["p99_worst_ratio"] = JsonNumber(r.p99_worst_ratio);
  j["memory_flat"] = r.memory_flat;
  j["p99_flat"] = r.p99_flat;
  Json mem = Json::array();
  for (const SoakMemorySample& m : r.memory) {
    mem.push_back({{"sequence_s", JsonNumber(m.sequence_s)},
                   {"wall_s", JsonNumber(m.wall_s)},
                   {"rss_mib", JsonNumber(Mib(static_cast<double>(m.rss_bytes)))}});
  }
  j["memory"] = std::move(mem);
  Json buckets = Json::array();
  for (const SoakUpdateBucket& b : r.buckets) {
    buckets.push_back({{"start_s", b.start_s},
                       {"end_s", b.end_s},
                       {"updates", b.updates},
                       {"median_ms", JsonNumber(b.median_ms)},
                       {"p90_ms", JsonNumber(b.p90_ms)},
                       {"p99_ms", JsonNumber(b.p99_ms)},
                       {"max_ms", JsonNumber(b.max_ms)}});
  }
  j["update_buckets"] = std::move(buckets);
  WriteTextFile((fs::path(dir) / "soak.json").string(), j.dump(2) + "\n");

  std::ostringstream md;
  md << std::fixed << std::setprecision(3);
  md << "| sequence time [s] | updates | median [ms] | p90 [ms] | p99 [ms] | max [ms] |\n"
     << "|---|---|---|---|---|---|\n";
  for (const SoakUpdateBucket& b : r.buckets) {
    md << "| " << std::setprecision(0) << b.start_s << "–" << b.end_s << std::setprecision(3)
       << " | " << b.updates << " | " << b.median_ms << " | " << b.p90_ms << " | " << b.p99_ms
       << " | " << b.max_ms << " |\n";
  }
  md << "\n| sequence time [s] | wall [s] | RSS [MiB] |\n|---|---|---|\n";
  for (const SoakMemorySample& m : r.memory) {
    md << "| " << std::setprecision(0) << m.sequence_s << " | " << std::setprecision(1) << m.wall_s
       << " | " << Mib(static_cast<double>(m.rss_bytes)) << " |\n";
  }
  const double last_mib = Mib(static_cast<double>(r.memory.back().rss_bytes));
  md << std::setprecision(1) << "\nRSS " << Mib(r.rss_reference_bytes) << " MiB at "
     << options.reference_s << " s, " << last_mib << " MiB at the end of the run (+"
     << std::setprecision(2) << 100.0 * r.rss_growth_total << " %), " << std::setprecision(1)
     << Mib(r.rss_after_run_bytes) << " MiB after it returned.\nKept outputs (trajectories, "
     << "displacement records, update times): " << Mib(r.outputs_bytes) << " MiB, "
     << Mib(r.outputs_bytes - r.outputs_reference_bytes) << " MiB of them after "
     << options.reference_s << " s.\nGrowth the outputs do not explain: " << std::setprecision(2)
     << 100.0 * r.rss_growth << " % (bound " << 100.0 * options.max_rss_growth
     << " %): " << (r.memory_flat ? "flat" : "GROWS")
     << "\nlast p99 / first p99: " << std::setprecision(3) << r.p99_ratio << " (bound "
     << options.max_p99_ratio << "): " << (r.p99_flat ? "flat" : "GROWS")
     << "; worst later p99 / first: " << r.p99_worst_ratio << "\n";
  WriteTextFile((fs::path(dir) / "soak.md").string(), md.str());
}

}  // namespace vikd
