# Toy profile (CI): every stage at minimal size.  Overlay on profiles/default.yaml.
profile: toy
demos:
  per_task: 2
  max_attempts: 10
keyposes:
  image_size: 64
