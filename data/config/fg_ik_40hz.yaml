# FG-IK as in the paper's factor-graph runs: nodes at 40 Hz in sync with the IMU.
node_rate_hz: 40
lag_s: 5
