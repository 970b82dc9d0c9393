# Default profile: runs on a 2-core CPU machine in a few hours and gives every
# table real numbers.  `make repro` runs it; params.yaml is generated from it
# (`python -m hypertasr profile default`).
profile: default
tasks: [pick_cube, stack_cube, push_cube, pull_cube, lift_peg_upright, place_sphere,
        pull_cube_tool, stack_pyramid, pick_size, place_cube]
demos:
  per_task: 20          # the paper: 20 demos per task
  seed_start: 10000000  # demo seeds [1e7, 1e7 + max_attempts); eval seeds stay below 1e6
  max_attempts: 60
  max_steps: 600
keyposes:
  image_size: 128       # GNFactor's setting
  stop_velocity: 0.1
  stop_buffer: 4
  depth_max: 2.0
seed: 0                 # encoder pretraining seed
language:
  max_length: 32
progress_encoder:       # stands in for the frozen SD VAE encoder (psi_t)
  image_size: 64
  latent_dim: 64
  channels: [32, 64, 128, 128]
  kl_weight: 0.1
  train: {steps: 2000, batch_size: 32, optimizer: adam, lr: 0.001, weight_decay: 0.0,
          schedule: constant, warmup: 0, grad_clip: 0.0, checkpoint_every: 500, log_every: 50,
          num_threads: 1}
backbone:               # stands in for 3DDA's frozen CLIP ResNet-50; masked-autoencoder pretraining
  width: 32
  stride: 8
  blocks: 2
  mask_ratio: 0.5
  mask_patch: 8
  train: {steps: 1000, batch_size: 32, optimizer: adamw, lr: 0.001, weight_decay: 0.05,
          schedule: cosine, warmup: 100, grad_clip: 0.0, checkpoint_every: 500, log_every: 50,
          num_threads: 1}
