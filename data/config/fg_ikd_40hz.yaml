# FG-IKD at the paper's smoother settings (section 5.2): nodes at 40 Hz in sync with the IMU,
# a 5 s lag, and a learned-displacement factor every node (40 Hz) over its 1 s window, so each
# factor skips 40 nodes. Use with --estimators=FG-IKD.
node_rate_hz: 40
displacement_rate_hz: 40
lag_s: 5
# The incremental solve (the default; docs/estimation.md "Incremental solve") keeps the
# elimination of the nodes older than 1.25 s between updates.
solver_incremental: true
# Marginalize every 0.1 s (4 nodes) in one prior instead of one node per update: the window
# spans 5.0-5.1 s, and one dense prior is built per batch instead of per update. On the
# validation sequences (seeds 6101, 6201, 6301, 6401 and the benchmark's seed 42) it also
# lowered the APE by 2-8 % against one node per update; on held-out seeds 7821-7824 by 11 %
# (geometric mean) but not on every sequence (docs/RESULTS.md; why is not understood).
marginalize_batch_s: 0.1
