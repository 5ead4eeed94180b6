# Learned displacement model for vikd (docs/learning.md). Written by apps/train/export.py;
# error_correlation_s added by scripts/displacement_diagnosis.py --write_model_yaml.
format: vikd-displacement-model
version: 1
onnx: displacement.onnx
input:
  name: imu
  shape: [N, 6, 400]
  dtype: float32
outputs:
  displacement: [N, 3]
  log_sigma: [N, 3]
window_s: 1.0
rate_hz: 400.0
samples: 400
frame: heading (gravity-aligned, yaw of window start)
channels: [wx, wy, wz, ax, ay, az]
units: {gyro: rad/s (bias compensated), accel: 'm/s^2, specific force, gravity NOT subtracted (bias compensated)',
  displacement: 'm, in H_i = Rz(yaw(R_W_I(t_i)))', log_sigma: log(m); covariance diag(exp(2 log_sigma))}
window: samples at t_j - (samples-1-k)*window_s/samples, k = 0..samples-1
log_sigma_clamp: [-6.0, 1.0]
architecture:
  name: resnet18_1d
  width: 16
  blocks: [2, 2, 2, 2]
  channels: [16, 32, 64, 128]
  stem: conv k7 s2 + BN + ReLU + maxpool k3 s2
  heads: global average pool -> Linear(3) displacement, Linear(3) log_sigma
  parameters: 243462
onnx_opset: 11
torch_version: 1.13.0a0
training:
  command: apps/train/train.py --data out/train_data/export --test_data out/train_data/export_test --val_fraction
    0.2 --out out/model_w16_3h --width 16 --epochs 400 --mse_epochs 10 --windows_per_epoch 10000 --val_stride_hz
    5 --batch 64 --lr 1e-4 --seed 1 --threads 1 --yaw_aug_deg 10 --max_minutes 40 --quiet
  seed: 1
  epochs_run: 229
  epochs: 400
  mse_epochs: 10
  best_epoch: 201
  best_phase: nll
  best_val_loss: -8.865328241287557
  optimizer: Adam lr 0.0001
  batch: 64
  windows_per_epoch: 10000
  stride_hz: 20.0
  val_windows_per_epoch: 11920
  loss: MSE for 10 epochs, then sum_axes(u + huber(e/sigma, delta=1.35))
  augmentation: {gyro_bias_rad_s: 0.01, accel_bias_m_s2: 0.1, tilt_deg: 2.0, yaw_deg: 10.0}
  threads: 1
  duration_s: 2422.9
  sequences:
    train: [flat_120s_seed101, flat_120s_seed103, flat_120s_seed104, flat_120s_seed105, flat_120s_seed106,
      flat_120s_seed107, flat_120s_seed109, flat_120s_seed110, flat_120s_seed111, flat_120s_seed112, flat_120s_seed113,
      flat_120s_seed114, flat_120s_seed115, flat_120s_seed116, flat_120s_seed117, flat_120s_seed119, flat_120s_seed120,
      flat_120s_seed123, flat_120s_seed124, flat_120s_seed125, obstacle_120s_seed401, obstacle_120s_seed402,
      obstacle_120s_seed403, obstacle_120s_seed404, obstacle_120s_seed405, obstacle_120s_seed406, obstacle_120s_seed407,
      obstacle_120s_seed408, obstacle_120s_seed409, obstacle_120s_seed410, obstacle_120s_seed411, obstacle_120s_seed412,
      obstacle_120s_seed413, obstacle_120s_seed415, obstacle_120s_seed417, obstacle_120s_seed418, obstacle_120s_seed419,
      obstacle_120s_seed421, obstacle_120s_seed423, obstacle_120s_seed424, slippery_120s_seed202, slippery_120s_seed203,
      slippery_120s_seed204, slippery_120s_seed205, slippery_120s_seed206, slippery_120s_seed207, slippery_120s_seed208,
      slippery_120s_seed209, slippery_120s_seed210, slippery_120s_seed211, slippery_120s_seed213, slippery_120s_seed214,
      slippery_120s_seed215, slippery_120s_seed216, slippery_120s_seed218, slippery_120s_seed220, slippery_120s_seed221,
      slippery_120s_seed222, slippery_120s_seed224, slippery_120s_seed225, soft_120s_seed301, soft_120s_seed302,
      soft_120s_seed303, soft_120s_seed304, soft_120s_seed305, soft_120s_seed306, soft_120s_seed307, soft_120s_seed308,
      soft_120s_seed310, soft_120s_seed311, soft_120s_seed313, soft_120s_seed314, soft_120s_seed315, soft_120s_seed316,
      soft_120s_seed318, soft_120s_seed320, soft_120s_seed322, soft_120s_seed323, soft_120s_seed324, soft_120s_seed325]
    val: [flat_120s_seed102, flat_120s_seed108, flat_120s_seed118, flat_120s_seed121, flat_120s_seed122,
      obstacle_120s_seed414, obstacle_120s_seed416, obstacle_120s_seed420, obstacle_120s_seed422, obstacle_120s_seed425,
      slippery_120s_seed201, slippery_120s_seed212, slippery_120s_seed217, slippery_120s_seed219, slippery_120s_seed223,
      soft_120s_seed309, soft_120s_seed312, soft_120s_seed317, soft_120s_seed319, soft_120s_seed321]
    test: [flat_120s_seed9101, flat_120s_seed9102, obstacle_120s_seed9401, obstacle_120s_seed9402, slippery_120s_seed9201,
      slippery_120s_seed9202, soft_120s_seed9301, soft_120s_seed9302]
  windows: {train: 190480, val: 47620, test: 19048}
  train_mean_displacement_m: [0.3085866406955338, 0.0018611379611173018, 5.642071028050532e-05]
metrics:
  val:
    windows: 47620
    rmse_m: {x: 0.14736724716980154, y: 0.06822060840640076, z: 0.014295543873954137}
    rmse_norm_m: 0.16301999731443043
    zero_motion_rmse_m: {x: 0.4278656194907181, y: 0.13180222297680863, z: 0.016090983619287316}
    zero_motion_rmse_norm_m: 0.4479952389006401
    constant_mean_rmse_m: {x: 0.29168210942319917, y: 0.13180590147103372, z: 0.016091083674256795}
    constant_mean_rmse_norm_m: 0.3204842766719961
    robust_nll: -8.85243929059416
    mse: 0.026575519524396907
    within_1sigma: {x: 0.6826963460730785, y: 0.6827383452330953, z: 0.6826963460730785}
    median_sigma_m: {x: 0.09415807627007168, y: 0.05001891377002561, z: 0.008865990251833548}
    within_1sigma_uncalibrated: {x: 0.629042419151617, y: 0.7139017219655607, z: 0.6983410331793364}
  test:
    windows: 19048
    rmse_m: {x: 0.1349241892537449, y: 0.06646240967778305, z: 0.014608679008034817}
    rmse_norm_m: 0.15111321003908837
    zero_motion_rmse_m: {x: 0.3987636233153381, y: 0.13402201967890276, z: 0.016201809073045265}
    zero_motion_rmse_norm_m: 0.42099504469248694
    constant_mean_rmse_m: {x: 0.26041285510093487, y: 0.13398836737968708, z: 0.016201664334466914}
    constant_mean_rmse_norm_m: 0.29330910593109916
    robust_nll: -8.762914402003515
    mse: 0.02283520224831764
    within_1sigma: {x: 0.6885237295254095, y: 0.6571293574128517, z: 0.6663691726165477}
    median_sigma_m: {x: 0.09600833347642003, y: 0.0493021155015224, z: 0.008865168015196241}
    within_1sigma_uncalibrated: {x: 0.628044939101218, y: 0.6910961780764384, z: 0.6811213775724485}
sigma_scale: [1.1401591462676093, 0.9260634565925292, 0.9616512884841205]
error_correlation_s: [4.102, 2.546, 0.826]
error_correlation_source: "scripts/displacement_diagnosis.py on the 20 validation runs of docs/learning.md\
  \ \xA713 (bash scripts/run_multiseed.sh --out out/val4 --seeds 6101-6105 --model this model), median\
  \ over sequences of the integrated correlation time"
