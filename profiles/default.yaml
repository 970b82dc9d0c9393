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
  max_move_steps: 200   # skip a seed whose solver makes a detour (one move over 200 control steps)
val:                    # held-out validation demos for the offline metric (val_demos@, val_keyposes@)
  per_task: 5
  seed_start: 30000000  # its own seed range, disjoint from the training demos' and the eval seeds
keyposes:
  image_size: 256       # rendered; the point-cloud policy reads 256 (3DDA: 256), the voxel policy model.voxel_image_size
  stop_velocity: 0.1
  stop_buffer: 4
  depth_max: 2.0
seed: 0                 # encoder pretraining seed
device: auto            # cpu | cuda | auto (cuda when available): training, eval policy, saliency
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
  crop: 128             # pretrain on 128 x 128 windows of the 256 images: the cost of 128, the same features (docs/experiments.md)
  train: {steps: 1000, batch_size: 32, optimizer: adamw, lr: 0.001, weight_decay: 0.05,
          schedule: cosine, warmup: 100, grad_clip: 0.0, checkpoint_every: 500, log_every: 50,
          num_threads: 1}
scene_bounds: [-0.40, -0.33, -0.02, 0.26, 0.33, 0.64]  # a 0.66 m cube: every demo target and object
model:                  # sizes; scene_bounds, image_size and psi_dim come from the keys above
  voxel_image_size: 128 # GNFactor's setting; at 256 the voxel policy gained nothing and cost more (docs/experiments.md)
  voxel_size: 20        # 3.3 cm voxels (paper: 100 over 1 m); 24 projects to 2.35 CPU-hours of training
  voxel_encoder_width: 16
  voxel_feature_dim: 32
  voxel_patch: 2
  perceiver_dim: 64
  perceiver_latents: 64
  perceiver_layers: 2
  pc_dim: 60
  pc_heads: 2
  diffusion_timesteps: 100
  sampling_steps: 2     # x0 prediction: 2 DDIM steps matched 10 in closed loop (+1.5 +- 3.2) at -26% episode time (docs/experiments.md)
  diffusion_prediction: sample  # paper/3DDA: epsilon; at 1500 steps epsilon did not learn (see README)
  pc_position: pointer     # a choice among scene points + offset; regressing across the workspace missed long moves by 8 cm (docs/experiments.md)
  pointer_radius: 0.06     # anchor among the tokens near the top-scoring one, not between two cubes (docs/experiments.md)
  pointer_vertical_weight: 0.25  # aim a raised target at the surface under it: +4.3 offline, +3.2 [+0.4, +6.0] closed loop over 8 seeds (docs/experiments.md)
  pc_token_pool: 2         # 16 x 16 scene tokens from the 32 x 32 map, the pointer among all 1024: +9 offline points over 128 x 128 (docs/experiments.md)
  voxel_adapter_width: 8   # HyperTASR 3D UNet 8-16-32-64; at 16 the distill ablation ran x1.36 its baseline (make bench)
  hypernet_steps: 8
  hypernet_rank: 8
train:                  # shared by every variant
  steps: 1500           # every variant sets its own (variants below)
  batch_size: 8
  optimizer: adam
  lr: 0.0001
  weight_decay: 0.0
  schedule: cosine
  warmup: 100
  grad_clip: 10.0
  checkpoint_every: 500
  log_every: 20
  num_threads: 2        # both cores; 2 threads are bit-reproducible run to run here, but their
                        # weights differ from 1 thread's (summation order), so the toy keeps 1
  sampling: task_balanced  # every task gets the same share of updates, whatever its demos' length
  world_size: 1         # DDP processes (torchrun); batch_size must be a multiple of it
variants:               # per-variant overrides of `train`: 10x the paper's rates (Tables 6-7: LAMB 5e-4,
                        # Adam 1e-4), which at 1500 steps left translation unlearned (docs/experiments.md),
                        # and 3000 steps for both paradigms: 18 such runs fill the 3 h budget; train_runs holds more
                        # (make bench models); gnfactor's offline hit rate was 12.5% at 1500 steps, 37% at 6000
  gnfactor: {optimizer: lamb, lr: 0.005, steps: 3000}
  gnfactor_hypertasr: {optimizer: lamb, lr: 0.005, steps: 3000}
  gnfactor_hypertasr_distill: {optimizer: lamb, lr: 0.005, steps: 3000}
  gnfactor_hypertasr_tau: {optimizer: lamb, lr: 0.005, steps: 3000}
  gnfactor_hypertasr_theta_omega: {optimizer: lamb, lr: 0.005, steps: 3000}
  3dda: {optimizer: adam, lr: 0.001, steps: 3000}
  3dda_transformer: {optimizer: adam, lr: 0.001, steps: 3000}
  3dda_hypertasr: {optimizer: adam, lr: 0.001, steps: 3000}
  3dda_hypertasr_tau: {optimizer: adam, lr: 0.001, steps: 3000}
  3dda_hypertasr_theta_omega: {optimizer: adam, lr: 0.001, steps: 3000}
train_runs:             # <variant>-<seed>: the train@, offline@, eval@ and summary@ stages; the claims' unit of
  runs:                 # replication is the run, so claims 1 and 2's four variants get 6 seeds,
                        # and every ablation gets 3
    gnfactor-0: {variant: gnfactor, seed: 0}
    gnfactor-1: {variant: gnfactor, seed: 1}
    gnfactor-2: {variant: gnfactor, seed: 2}
    gnfactor-3: {variant: gnfactor, seed: 3}
    gnfactor-4: {variant: gnfactor, seed: 4}
    gnfactor-5: {variant: gnfactor, seed: 5}
    gnfactor_hypertasr-0: {variant: gnfactor_hypertasr, seed: 0}
    gnfactor_hypertasr-1: {variant: gnfactor_hypertasr, seed: 1}
    gnfactor_hypertasr-2: {variant: gnfactor_hypertasr, seed: 2}
    gnfactor_hypertasr-3: {variant: gnfactor_hypertasr, seed: 3}
    gnfactor_hypertasr-4: {variant: gnfactor_hypertasr, seed: 4}
    gnfactor_hypertasr-5: {variant: gnfactor_hypertasr, seed: 5}
    gnfactor_hypertasr_distill-0: {variant: gnfactor_hypertasr_distill, seed: 0}
    gnfactor_hypertasr_distill-1: {variant: gnfactor_hypertasr_distill, seed: 1}
    gnfactor_hypertasr_distill-2: {variant: gnfactor_hypertasr_distill, seed: 2}
    gnfactor_hypertasr_tau-0: {variant: gnfactor_hypertasr_tau, seed: 0}
    gnfactor_hypertasr_tau-1: {variant: gnfactor_hypertasr_tau, seed: 1}
    gnfactor_hypertasr_tau-2: {variant: gnfactor_hypertasr_tau, seed: 2}
    gnfactor_hypertasr_theta_omega-0: {variant: gnfactor_hypertasr_theta_omega, seed: 0}
    gnfactor_hypertasr_theta_omega-1: {variant: gnfactor_hypertasr_theta_omega, seed: 1}
    gnfactor_hypertasr_theta_omega-2: {variant: gnfactor_hypertasr_theta_omega, seed: 2}
    3dda-0: {variant: 3dda, seed: 0}
    3dda-1: {variant: 3dda, seed: 1}
    3dda-2: {variant: 3dda, seed: 2}
    3dda-3: {variant: 3dda, seed: 3}
    3dda-4: {variant: 3dda, seed: 4}
    3dda-5: {variant: 3dda, seed: 5}
    3dda_transformer-0: {variant: 3dda_transformer, seed: 0}
    3dda_transformer-1: {variant: 3dda_transformer, seed: 1}
    3dda_transformer-2: {variant: 3dda_transformer, seed: 2}
    3dda_hypertasr-0: {variant: 3dda_hypertasr, seed: 0}
    3dda_hypertasr-1: {variant: 3dda_hypertasr, seed: 1}
    3dda_hypertasr-2: {variant: 3dda_hypertasr, seed: 2}
    3dda_hypertasr-3: {variant: 3dda_hypertasr, seed: 3}
    3dda_hypertasr-4: {variant: 3dda_hypertasr, seed: 4}
    3dda_hypertasr-5: {variant: 3dda_hypertasr, seed: 5}
    3dda_hypertasr_tau-0: {variant: 3dda_hypertasr_tau, seed: 0}
    3dda_hypertasr_tau-1: {variant: 3dda_hypertasr_tau, seed: 1}
    3dda_hypertasr_tau-2: {variant: 3dda_hypertasr_tau, seed: 2}
    3dda_hypertasr_theta_omega-0: {variant: 3dda_hypertasr_theta_omega, seed: 0}
    3dda_hypertasr_theta_omega-1: {variant: 3dda_hypertasr_theta_omega, seed: 1}
    3dda_hypertasr_theta_omega-2: {variant: 3dda_hypertasr_theta_omega, seed: 2}
train_augment_shift: 0.10   # metres per axis, then (first) a turn of up to 20 degrees about the
train_augment_yaw_deg: 20.0 # vertical axis through the workspace centre: RVT's scene augmentation
offline:                # the offline keypose metric (offline@<variant>-<seed>) on the validation demos
  hit_cm: 3.0           # a hit: within 3 cm of the target keypose,
  hit_cm_gripper_change: 1.5  # 1.5 cm where the gripper opens or closes,
  hit_deg: 15.0         # within 15 degrees (the gripper's 180-degree symmetry allowed), gripper right
  noop_cm: 1.0          # a no-op: within 1 cm of the current pose ...
  noop_target_cm: 3.0   # ... while the target is more than 3 cm away
eval:                   # closed-loop evaluation (eval@<variant>-<seed>) and the oracle
  seeds: [0, 1, 2, 3, 4]  # the paper: 5 eval seeds
  # The paper: 25.  Here 3: 22 runs x 5 seeds x 10 tasks x 3 = 3300 episodes.  Most failures run to the
  # 25-keypose limit unless one of the executor's two `stuck` rules ends them first (a skipped keypose
  # asked for twice, or three small moves in a row).  The report gives the measured stage times, and its
  # power table says what more episodes would buy.
  episodes_per_task: 3
  max_keyposes: 25      # the paper's limit
  workers: 2            # one simulator per core; results do not depend on it
  backend: local        # local | ray (RAY_ADDRESS, or a local cluster); results do not depend on it
report:                 # the report stage and its attention maps (saliency@<variant>)
  saliency_variants: [gnfactor, gnfactor_hypertasr, 3dda, 3dda_hypertasr]
  saliency_tasks: [pick_cube, stack_cube]
  saliency_episode: 0
  saliency_seed: 0       # the seed of the pictured runs: attention maps, and rollout_variant's strips
  rollout_variant: 3dda_hypertasr
  alpha: 0.05           # one-sided Welch t-tests across seeds
  min_effect: 0.05      # 5 points: smaller improvements do not count as the claimed effect
  equivalence_margin: 0.05  # claim 6, TOST margin (absolute success rate)
  claim_ci_target: 0.05 # the power calculation: runs per variant for a 95% CI half-width <= 5 points
  commit: ""            # set with `dvc exp run -S report.commit=$(git rev-parse HEAD)`; see README
