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
  crop: 0               # the whole image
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
  sampling_steps: 10              # epsilon prediction needs more DDIM steps than the default profile's x0 (2)
  pc_position: absolute           # 3DDA denoises the normalised world position
  pc_token_pool: 1                # one token per feature pixel (no pointer to refine)
train:
  steps: 200000
  batch_size: 1
device: cuda            # fail early on a machine without a GPU rather than train 200k steps on the CPU
variants:               # the paper: GNFactor LAMB 5e-4 for 200k iterations, batch 1, one GPU (no DDP);
                        # 3DDA Adam 1e-4 for 600k, batch 240 over four GPUs (DDP: 60 per GPU)
  gnfactor: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr_distill: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr_tau: {steps: 200000, lr: 0.0005}
  gnfactor_hypertasr_theta_omega: {steps: 200000, lr: 0.0005}
  3dda: {steps: 600000, lr: 0.0001, batch_size: 240, world_size: 4}
  3dda_transformer: {steps: 600000, lr: 0.0001, batch_size: 240, world_size: 4}
  3dda_hypertasr: {steps: 600000, lr: 0.0001, batch_size: 240, world_size: 4}
  3dda_hypertasr_tau: {steps: 600000, lr: 0.0001, batch_size: 240, world_size: 4}
  3dda_hypertasr_theta_omega: {steps: 600000, lr: 0.0001, batch_size: 240, world_size: 4}
eval:                   # the paper: 5 seeds x 25 episodes per task, at most 25 keyposes
  episodes_per_task: 25
