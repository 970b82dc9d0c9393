# The paper's protocol at GPU scale.  Overlay on profiles/default.yaml.
profile: paper
demos:
  per_task: 20
  max_attempts: 80
keyposes:
  image_size: 128
progress_encoder:
  train: {steps: 20000, batch_size: 64}
backbone:
  width: 64
  train: {steps: 20000, batch_size: 64}
model:
  voxel_size: 100
  voxel_feature_dim: 128
  voxel_patch: 5
  perceiver_dim: 512
  perceiver_latents: 2048
  perceiver_layers: 6
  pc_dim: 120
  pc_heads: 4
train:
  steps: 200000
  batch_size: 1
