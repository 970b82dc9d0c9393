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
