# Toy profile (CI): every stage at minimal size.  Overlay on profiles/default.yaml.
profile: toy
demos:
  per_task: 2
  max_attempts: 10
keyposes:
  image_size: 64
progress_encoder:
  image_size: 32
  channels: [16, 32]
  train: {steps: 10, batch_size: 4, checkpoint_every: 5, log_every: 5}
backbone:
  width: 8
  blocks: 1
  train: {steps: 10, batch_size: 4, warmup: 2, checkpoint_every: 5, log_every: 5}
