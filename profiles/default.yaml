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
