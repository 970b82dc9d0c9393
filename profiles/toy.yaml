# Toy profile (CI): every stage at minimal size.  Overlay on profiles/default.yaml.
profile: toy
demos:
  per_task: 2
  max_attempts: 10
val:
  per_task: 1
keyposes:
  image_size: 64
progress_encoder:
  image_size: 32
  channels: [16, 32]
  train: {steps: 10, batch_size: 4, checkpoint_every: 5, log_every: 5}
backbone:
  width: 8
  stride: 4             # 64 px / 4 = 16: the 2D adapter needs >= 9 per side
  crop: 32
  blocks: 1
  train: {steps: 10, batch_size: 4, warmup: 2, checkpoint_every: 5, log_every: 5}
model:
  voxel_image_size: 32  # the voxel policy reads every second pixel, as the default profile's
  voxel_size: 12
  voxel_encoder_width: 4
  voxel_feature_dim: 8
  perceiver_dim: 24
  perceiver_latents: 8
  perceiver_layers: 1
  pc_dim: 12
  pc_heads: 2
  sampling_steps: 2
  hypernet_steps: 2
  hypernet_rank: 2
train:
  steps: 4
  batch_size: 2
  warmup: 1
  checkpoint_every: 2
  log_every: 2
  num_threads: 1
variants:               # the default profile's per-variant step counts, back to the toy's
  gnfactor: {steps: 4}
  gnfactor_hypertasr: {steps: 4}
  gnfactor_hypertasr_distill: {steps: 4}
  gnfactor_hypertasr_tau: {steps: 4}
  gnfactor_hypertasr_theta_omega: {steps: 4}
  3dda: {steps: 4}
  3dda_transformer: {steps: 4}
  3dda_hypertasr: {steps: 4}
  3dda_hypertasr_tau: {steps: 4}
  3dda_hypertasr_theta_omega: {steps: 4}
train_runs:             # one seed per variant (replaces the default profile's list)
  runs:
    gnfactor-0: {variant: gnfactor, seed: 0}
    gnfactor_hypertasr-0: {variant: gnfactor_hypertasr, seed: 0}
    gnfactor_hypertasr_distill-0: {variant: gnfactor_hypertasr_distill, seed: 0}
    gnfactor_hypertasr_tau-0: {variant: gnfactor_hypertasr_tau, seed: 0}
    gnfactor_hypertasr_theta_omega-0: {variant: gnfactor_hypertasr_theta_omega, seed: 0}
    3dda-0: {variant: 3dda, seed: 0}
    3dda_transformer-0: {variant: 3dda_transformer, seed: 0}
    3dda_hypertasr-0: {variant: 3dda_hypertasr, seed: 0}
    3dda_hypertasr_tau-0: {variant: 3dda_hypertasr_tau, seed: 0}
    3dda_hypertasr_theta_omega-0: {variant: 3dda_hypertasr_theta_omega, seed: 0}
eval:                   # 2 seeds x 10 tasks x 1 episode of at most 3 keyposes per trained run
  seeds: [0, 1]
  episodes_per_task: 1
  max_keyposes: 3
  workers: 2
