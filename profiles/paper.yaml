# The paper's protocol at GPU scale.  Overlay on profiles/default.yaml.
profile: paper
demos:
  per_task: 20
  max_attempts: 80
keyposes:
  image_size: 128
