// Soak run: one long sequence through one estimator, watching memory and update time over
// sequence time (docs/robustness.md "Soak"). A leak or a window that keeps growing shows as
// resident memory that climbs after the window has filled; an accumulating cost (a cache that
// is never trimmed, a list scanned per update) as a p99 update time that rises bucket by bucket.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vikd/io/sequence.h"
#include "vikd/runner/estimator_runner.h"

namespace vikd {

struct SoakOptions {
  /// Resident memory is sampled each time this much sequence time has been fed [s].
  double memory_sample_s = 60.0;
  /// Update times are summarized per bucket of this much sequence time [s].
  double update_bucket_s = 600.0;
  /// Growth is measured against the memory sample at this sequence time [s] (the window and
  /// the solver's workspaces have reached their size by then).
  double reference_s = 60.0;
  /// Pass/fail bounds: the growth of RSS after reference_s that the kept outputs do not
  /// explain, as a fraction of RSS at reference_s; and the last bucket's p99 over the first
  /// bucket's (a cost that accumulates shows there; a busy machine in between does not).
  double max_rss_growth = 0.05;
  double max_p99_ratio = 1.25;
  bool IsValid(std::string* why) const;
};

struct SoakMemorySample {
  double sequence_s = 0.0;  // sequence time fed when sampled
  double wall_s = 0.0;      // wall time since the run started
  int64_t rss_bytes = 0;    // resident set size of the process
};

struct SoakUpdateBucket {
  double start_s = 0.0, end_s = 0.0;  // sequence time [s] since the first update
  int64_t updates = 0;
  double median_ms = 0.0, p90_ms = 0.0, p99_ms = 0.0, max_ms = 0.0;
};

struct SoakResult {
  std::vector<SoakMemorySample> memory;
  std::vector<SoakUpdateBucket> buckets;
  double rss_reference_bytes = 0.0;  // the sample at reference_s
  double rss_after_run_bytes = 0.0;  // after RunEstimator returned (not judged)
  /// What the run keeps by design and grows linearly with the sequence: the final, online
  /// and IMU-rate trajectories, the displacement records and the per-update times [bytes]
  /// at the end and at reference_s (assumed proportional to sequence time).
  double outputs_bytes = 0.0;
  double outputs_reference_bytes = 0.0;
  /// (last in-run sample − reference − (outputs − outputs at reference)) / reference: the
  /// growth that the kept outputs do not explain. This is what max_rss_growth bounds.
  double rss_growth = 0.0;
  double rss_growth_total = 0.0;  // last in-run sample / reference − 1, outputs included
  double p99_ratio = 0.0;         // last bucket's p99 / first bucket's p99
  double p99_worst_ratio = 0.0;   // largest later bucket's p99 / first bucket's p99
  bool memory_flat = false;       // rss_growth ≤ max_rss_growth (outputs excluded)
  bool p99_flat = false;          // p99_ratio ≤ max_p99_ratio
  double duration_s = 0.0, processing_s = 0.0;
  RunResult run;
};

/// The resident set size of this process [bytes] (/proc/self/statm), or −1 where unavailable.
int64_t CurrentRssBytes();

/// Update-time quantiles per bucket of `bucket_s` sequence time. `t_ns` (the update times of
/// the sequence) and `update_ms` are parallel; CHECKs that they are. Empty buckets are left out.
std::vector<SoakUpdateBucket> BucketUpdateTimes(const std::vector<Timestamp>& t_ns,
                                                const std::vector<double>& update_ms,
                                                double bucket_s);

/// Runs `config` over `sequence`, sampling memory and summarizing update times. Throws
/// InputError for invalid options, a sequence shorter than two buckets, or what RunEstimator
/// throws.
SoakResult RunSoak(const Sequence& sequence, const EstimatorConfig& config,
                   const SoakOptions& options);

/// Writes soak.json (options, verdicts, memory samples, buckets) and soak.md (the two tables)
/// into `dir`. Throws InputError when a file cannot be written.
void WriteSoakReport(const SoakResult& result, const SoakOptions& options, const std::string& dir);

}  // namespace vikd
