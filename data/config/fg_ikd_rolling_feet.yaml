# Superseded by data/config/rolling_feet.yaml (a leg-odometry scale state, 25 December 2026);
# kept because docs/learning.md section 15 and a system test measure these weights.
# FG-IKD for legs whose kinematic error is systematic, like the rolling feet of a real robot
# (vikd_simulate --foot_radius_m=0.03: leg odometry under-reads the speed by ~5 %, which no
# per-sample slip test rejects). The default weights trust the legs to ~1 cm per 5 s and give
# the learned displacement a 64x correlation inflation, so the network cannot correct them.
# Here the legs carry a correlated-error floor the size of that systematic error and the
# displacement factors a 4x inflation. Chosen on validation seeds 6101-6105 + 100k (k = 0
# gait signature, 3 cm rolling feet) among floors 0.02-0.4 m/s and inflation factors 1-64,
# with and without a loose horizontal leg-velocity bias; held-out numbers in
# docs/learning.md section 15. FG-IK gains nothing from the same floor (fresh seeds: APE
# +2 ... +26 % per terrain), so the gain is the network's. Oracle (true displacement): 5 m RPE
# -41 ... -45 %; model A of section 14: -11 ... -27 %, with a heading error up to 2.8 deg.
leg_velocity_sigma_floor: 0.3
displacement_correlation_inflation_factor: 4
