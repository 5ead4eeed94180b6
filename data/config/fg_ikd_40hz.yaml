# FG-IKD at the paper's smoother settings (section 5.2): nodes at 40 Hz in sync with the IMU,
# a 5 s lag, and a learned-displacement factor every node (40 Hz) over its 1 s window, so each
# factor skips 40 nodes. Use with --estimators=FG-IKD. The window solver re-solves the whole
# window every update, which is costly at this setting (speed: scripts/run_benchmarks.sh,
# docs/RESULTS.md; an incremental solve is open work).
node_rate_hz: 40
displacement_rate_hz: 40
lag_s: 5
