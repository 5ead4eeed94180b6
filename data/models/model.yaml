# Learned displacement model for vikd (docs/learning.md). Written by apps/train/export.py.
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
    0.25 --out out/model_w16 --width 16 --epochs 200 --mse_epochs 10 --windows_per_epoch 10000 --val_stride_hz
    5 --batch 64 --lr 1e-4 --seed 1 --threads 1 --yaw_aug_deg 10 --max_minutes 33 --quiet
  seed: 1
  epochs_run: 168
  epochs: 200
  mse_epochs: 10
  best_epoch: 83
  best_phase: nll
  best_val_loss: -7.317173677573733
  optimizer: Adam lr 0.0001
  batch: 64
  windows_per_epoch: 10000
  stride_hz: 20.0
  val_windows_per_epoch: 4768
  loss: MSE for 10 epochs, then sum_axes(u + huber(e/sigma, delta=1.35))
  augmentation: {gyro_bias_rad_s: 0.01, accel_bias_m_s2: 0.1, tilt_deg: 2.0, yaw_deg: 10.0}
  threads: 1
  duration_s: 2001.3
  sequences:
    train: [flat_120s_seed101, flat_120s_seed102, flat_120s_seed103, flat_120s_seed104, flat_120s_seed106,
      flat_120s_seed107, flat_120s_seed108, flat_120s_seed110, obstacle_120s_seed403, obstacle_120s_seed404,
      obstacle_120s_seed405, obstacle_120s_seed406, obstacle_120s_seed407, obstacle_120s_seed408, obstacle_120s_seed409,
      obstacle_120s_seed410, slippery_120s_seed201, slippery_120s_seed203, slippery_120s_seed205, slippery_120s_seed206,
      slippery_120s_seed207, slippery_120s_seed208, slippery_120s_seed209, slippery_120s_seed210, soft_120s_seed302,
      soft_120s_seed303, soft_120s_seed304, soft_120s_seed305, soft_120s_seed306, soft_120s_seed307, soft_120s_seed309,
      soft_120s_seed310]
    val: [flat_120s_seed105, flat_120s_seed109, obstacle_120s_seed401, obstacle_120s_seed402, slippery_120s_seed202,
      slippery_120s_seed204, soft_120s_seed301, soft_120s_seed308]
    test: [flat_120s_seed9101, flat_120s_seed9102, obstacle_120s_seed9401, obstacle_120s_seed9402, slippery_120s_seed9201,
      slippery_120s_seed9202, soft_120s_seed9301, soft_120s_seed9302]
  windows: {train: 76192, val: 19048, test: 19048}
  train_mean_displacement_m: [0.3040176019590711, 0.0030779805454662283, 6.751716975210289e-05]
metrics:
  val:
    windows: 19048
    rmse_m: {x: 0.2724511376552221, y: 0.12796323301467277, z: 0.014732862019789393}
    rmse_norm_m: 0.3013656726246155
    zero_motion_rmse_m: {x: 0.41229811113517284, y: 0.13616778087837142, z: 0.016103496071716173}
    zero_motion_rmse_norm_m: 0.43450054036871316
    constant_mean_rmse_m: {x: 0.28365866897610853, y: 0.13587281968629883, z: 0.016103637610800622}
    constant_mean_rmse_norm_m: 0.31493331160596955
    robust_nll: -7.314203359733926
    mse: 0.09082126863648693
    within_1sigma: {x: 0.5671461570768584, y: 0.7422826543469131, z: 0.6029504409911802}
    median_sigma_m: {x: 0.1923205406527384, y: 0.0940079926610822, z: 0.01076104423163282}
  test:
    windows: 19048
    rmse_m: {x: 0.24603521173659038, y: 0.11402383141571698, z: 0.015532708962005233}
    rmse_norm_m: 0.2716174232126631
    zero_motion_rmse_m: {x: 0.41689791126525366, y: 0.12110966520906574, z: 0.017180077703924056}
    zero_motion_rmse_norm_m: 0.4344727546052769
    constant_mean_rmse_m: {x: 0.2688541438199582, y: 0.12125194180205964, z: 0.017180084840067875}
    constant_mean_rmse_norm_m: 0.2954314461174448
    robust_nll: -7.331745928368121
    mse: 0.07377602459268694
    within_1sigma: {x: 0.5760709785804284, y: 0.7709995800083999, z: 0.5790634187316254}
    median_sigma_m: {x: 0.20103037822590342, y: 0.09151916633315837, z: 0.010401572498357652}
