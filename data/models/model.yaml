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
    5 --batch 64 --lr 1e-4 --seed 1 --threads 1 --yaw_aug_deg 10 --max_minutes 30 --quiet
  seed: 1
  epochs_run: 200
  epochs: 200
  mse_epochs: 10
  best_epoch: 132
  best_phase: nll
  best_val_loss: -8.542177694303945
  optimizer: Adam lr 0.0001
  batch: 64
  windows_per_epoch: 10000
  stride_hz: 20.0
  val_windows_per_epoch: 4768
  loss: MSE for 10 epochs, then sum_axes(u + huber(e/sigma, delta=1.35))
  augmentation: {gyro_bias_rad_s: 0.01, accel_bias_m_s2: 0.1, tilt_deg: 2.0, yaw_deg: 10.0}
  threads: 1
  duration_s: 1468.2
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
  train_mean_displacement_m: [0.31133793932364096, 1.5813623261936367e-05, 8.23346945258778e-05]
metrics:
  val:
    windows: 19048
    rmse_m: {x: 0.16498386696803075, y: 0.06634752064558434, z: 0.015168204577232005}
    rmse_norm_m: 0.17847056980252457
    zero_motion_rmse_m: {x: 0.40600122096353713, y: 0.1360730610435124, z: 0.01702845870156081}
    zero_motion_rmse_norm_m: 0.42853569019555976
    constant_mean_rmse_m: {x: 0.2911773747618125, y: 0.13607106419391812, z: 0.017028532834043132}
    constant_mean_rmse_norm_m: 0.3218533346332227
    robust_nll: -8.532284857428651
    mse: 0.03185174428563779
    within_1sigma: {x: 0.5523414531709366, y: 0.6750839983200336, z: 0.6417471650566988}
    median_sigma_m: {x: 0.08089192465121538, y: 0.05436831635828607, z: 0.008437318835259486}
  test:
    windows: 19048
    rmse_m: {x: 0.15534575196593095, y: 0.07479150929507501, z: 0.014903193898967989}
    rmse_norm_m: 0.17305541801655955
    zero_motion_rmse_m: {x: 0.3987636233153381, y: 0.13402201967890276, z: 0.016201809073045265}
    zero_motion_rmse_norm_m: 0.42099504469248694
    constant_mean_rmse_m: {x: 0.2604963318059077, y: 0.13402162491163605, z: 0.016201663701568}
    constant_mean_rmse_norm_m: 0.29339841297285013
    robust_nll: -8.275258826621032
    mse: 0.029948177704886163
    within_1sigma: {x: 0.4730680386392272, y: 0.6142902141957161, z: 0.6245275094498111}
    median_sigma_m: {x: 0.07414129044270953, y: 0.04754138816284602, z: 0.008483328737120899}
