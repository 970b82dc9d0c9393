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
  diffusion_prediction: epsilon   # 3DDA predicts the noise
train:
  steps: 200000
  batch_size: 1
variants:               # the paper: GNFactor LAMB 5e-4 for 200k iterations, 3DDA Adam 1e-4 for 600k
  gnfactor: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr_distill: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr_tau: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr_theta_omega: {steps: 200000, lr: 0.0005}
  3dda: {steps: 600000, lr: 0.0001}
  3dda_transformer: {steps: 600000, lr: 0.0001}
  3dda_hypertasr: {steps: 600000, lr: 0.0001}
  3dda_hypertasr_tau: {steps: 600000, lr: 0.0001}
  3dda_hypertasr_theta_omega: {steps: 600000, lr: 0.0001}
eval:                   # the paper: 5 seeds x 25 episodes per task, at most 25 keyposes
  episodes_per_task: 25
