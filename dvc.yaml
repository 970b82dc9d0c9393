# The HyperTASR reproduction DAG.  Every stage lists its script, the src/
# modules it imports, its data, and exactly the params keys it reads.  The
# environment settings that change results (thread counts, CPU instruction
# set, llvmpipe vector width) are part of each cmd so they enter dvc.lock.
vars:
  # Every setting that changes results between x86-64 hosts of one class, pinned for every
  # stage (docs/determinism.md says why each one is here).
  - pins: >-
      env OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OPENBLAS_CORETYPE=Haswell
      ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2 MKL_CBWR=AVX2
      NPY_DISABLE_CPU_FEATURES="AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL"
      LP_NUM_THREADS=1 LP_NATIVE_VECTOR_WIDTH=256 PYTHONHASHSEED=0
stages:
  demos:
    foreach: ${tasks}
    do:
      cmd: ${pins} python stages/demos.py --task ${item}
      deps:
        - stages/demos.py
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/demos.py
        - src/hypertasr/errors.py
        - src/hypertasr/io
        - src/hypertasr/models/__init__.py
        - src/hypertasr/models/variants.py
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/demos.py
        - src/hypertasr/sim
        - src/hypertasr/stage.py
      params:
        - profile
        - demos
      outs:
        - data/demos/${item}
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/demos@${item}.json:
            cache: false
  keyposes:
    foreach: ${tasks}
    do:
      cmd: ${pins} python stages/keyposes.py --task ${item}
      deps:
        - stages/keyposes.py
        - data/demos/${item}
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/keyframes.py
        - src/hypertasr/data/keyposes.py
        - src/hypertasr/data/trajectories.py
        - src/hypertasr/errors.py
        - src/hypertasr/geometry.py
        - src/hypertasr/io
        - src/hypertasr/models/__init__.py
        - src/hypertasr/models/variants.py
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/keyposes.py
        - src/hypertasr/sim/__init__.py
        - src/hypertasr/sim/base.py
        - src/hypertasr/sim/brdf_lut.py
        - src/hypertasr/sim/brdf_lut_512.npz
        - src/hypertasr/sim/colors.py
        - src/hypertasr/sim/make.py
        - src/hypertasr/sim/registry.py
        - src/hypertasr/sim/tasks
        - src/hypertasr/stage.py
      params:
        - profile
        - keyposes
      outs:
        - data/keyposes/${item}
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/keyposes@${item}.json:
            cache: false
  val_demos:
    foreach: ${tasks}
    do:
      cmd: ${pins} python stages/demos.py --task ${item} --split val
      deps:
        - stages/demos.py
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/demos.py
        - src/hypertasr/errors.py
        - src/hypertasr/io
        - src/hypertasr/models/__init__.py
        - src/hypertasr/models/variants.py
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/demos.py
        - src/hypertasr/sim
        - src/hypertasr/stage.py
      params:
        - profile
        - demos
        - val
      outs:
        - data/val/demos/${item}
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/val_demos@${item}.json:
            cache: false
  val_keyposes:
    foreach: ${tasks}
    do:
      cmd: ${pins} python stages/keyposes.py --task ${item} --split val
      deps:
        - stages/keyposes.py
        - data/val/demos/${item}
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/keyframes.py
        - src/hypertasr/data/keyposes.py
        - src/hypertasr/data/trajectories.py
        - src/hypertasr/errors.py
        - src/hypertasr/geometry.py
        - src/hypertasr/io
        - src/hypertasr/models/__init__.py
        - src/hypertasr/models/variants.py
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/keyposes.py
        - src/hypertasr/sim/__init__.py
        - src/hypertasr/sim/base.py
        - src/hypertasr/sim/brdf_lut.py
        - src/hypertasr/sim/brdf_lut_512.npz
        - src/hypertasr/sim/colors.py
        - src/hypertasr/sim/make.py
        - src/hypertasr/sim/registry.py
        - src/hypertasr/sim/tasks
        - src/hypertasr/stage.py
      params:
        - profile
        - keyposes
      outs:
        - data/val/keyposes/${item}
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/val_keyposes@${item}.json:
            cache: false
  dataset:
    cmd: ${pins} python stages/dataset.py
    deps:
      - stages/dataset.py
      - data/keyposes
      - src/hypertasr/__init__.py
      - src/hypertasr/config
      - src/hypertasr/errors.py
      - src/hypertasr/io
      - src/hypertasr/models/__init__.py
      - src/hypertasr/models/variants.py
      - src/hypertasr/pipeline/__init__.py
      - src/hypertasr/pipeline/dataset.py
      - src/hypertasr/report/__init__.py
      - src/hypertasr/report/composition.py
      - src/hypertasr/report/format.py
      - src/hypertasr/report/tables.py
      - src/hypertasr/sim/__init__.py
      - src/hypertasr/sim/registry.py
      - src/hypertasr/stage.py
    params:
      - profile
      - tasks
    outs:
      # Reports are committed to git (reviewers read them without DVC), so
      # they are the one kind of output kept out of the DVC cache.
      - reports/tables/dataset.md:
          cache: false
      - reports/tables/dataset.tex:
          cache: false
    metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
      - runs/timing/stages/dataset.json:
          cache: false
  language:
    cmd: ${pins} HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1 python stages/language.py
    deps:
      - stages/language.py
      - src/hypertasr/__init__.py
      - src/hypertasr/config
      - src/hypertasr/encoders/__init__.py
      - src/hypertasr/encoders/language.py
      - src/hypertasr/errors.py
      - src/hypertasr/io
      - src/hypertasr/models/__init__.py
      - src/hypertasr/models/variants.py
      - src/hypertasr/pipeline/__init__.py
      - src/hypertasr/pipeline/language.py
      - src/hypertasr/sim/__init__.py
      - src/hypertasr/sim/registry.py
      - src/hypertasr/stage.py
    params:
      - profile
      - tasks
      - language
    outs:
      - data/language
    metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
      - runs/timing/stages/language.json:
          cache: false
  progress_encoder:
    cmd: ${pins} python stages/progress_encoder.py
    deps:
      - stages/progress_encoder.py
      - data/keyposes
      - src/hypertasr/__init__.py
      - src/hypertasr/config
      - src/hypertasr/data/__init__.py
      - src/hypertasr/data/augment.py
      - src/hypertasr/data/bounds.py
      - src/hypertasr/data/dataset.py
      - src/hypertasr/devices.py
      - src/hypertasr/encoders/__init__.py
      - src/hypertasr/encoders/backbone.py
      - src/hypertasr/encoders/images.py
      - src/hypertasr/encoders/language.py
      - src/hypertasr/encoders/store.py
      - src/hypertasr/encoders/vae.py
      - src/hypertasr/errors.py
      - src/hypertasr/geometry.py
      - src/hypertasr/io
      - src/hypertasr/models/__init__.py
      - src/hypertasr/models/variants.py
      - src/hypertasr/pipeline/__init__.py
      - src/hypertasr/pipeline/progress_encoder.py
      - src/hypertasr/seeding.py
      - src/hypertasr/sim/__init__.py
      - src/hypertasr/sim/registry.py
      - src/hypertasr/stage.py
      - src/hypertasr/train
    params:
      - profile
      - device
      - tasks
      - seed
      - progress_encoder
    outs:
      - data/encoders/progress_encoder
    metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
      - runs/timing/stages/progress_encoder.json:
          cache: false
  backbone:
    cmd: ${pins} python stages/backbone.py
    deps:
      - stages/backbone.py
      - data/keyposes
      - src/hypertasr/__init__.py
      - src/hypertasr/config
      - src/hypertasr/data/__init__.py
      - src/hypertasr/data/augment.py
      - src/hypertasr/data/bounds.py
      - src/hypertasr/data/dataset.py
      - src/hypertasr/devices.py
      - src/hypertasr/encoders/__init__.py
      - src/hypertasr/encoders/backbone.py
      - src/hypertasr/encoders/images.py
      - src/hypertasr/encoders/language.py
      - src/hypertasr/encoders/store.py
      - src/hypertasr/encoders/vae.py
      - src/hypertasr/errors.py
      - src/hypertasr/geometry.py
      - src/hypertasr/io
      - src/hypertasr/models/__init__.py
      - src/hypertasr/models/variants.py
      - src/hypertasr/pipeline/__init__.py
      - src/hypertasr/pipeline/backbone.py
      - src/hypertasr/seeding.py
      - src/hypertasr/sim/__init__.py
      - src/hypertasr/sim/registry.py
      - src/hypertasr/stage.py
      - src/hypertasr/train
    params:
      - profile
      - device
      - tasks
      - seed
      - backbone
    outs:
      - data/encoders/backbone
    metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
      - runs/timing/stages/backbone.json:
          cache: false
  train:
    foreach: ${train_runs.runs}  # <variant>-<seed>: {variant, seed}
    do:
      cmd: ${pins} python stages/train.py --run ${key}
      deps:
        - stages/train.py
        - data/keyposes
        - data/language
        - data/encoders/backbone
        - data/encoders/progress_encoder
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/augment.py
        - src/hypertasr/data/bounds.py
        - src/hypertasr/data/dataset.py
        - src/hypertasr/devices.py
        - src/hypertasr/encoders/__init__.py
        - src/hypertasr/encoders/backbone.py
        - src/hypertasr/encoders/frozen.py
        - src/hypertasr/encoders/language.py
        - src/hypertasr/encoders/store.py
        - src/hypertasr/encoders/vae.py
        - src/hypertasr/errors.py
        - src/hypertasr/geometry.py
        - src/hypertasr/io
        - src/hypertasr/models
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/train.py
        - src/hypertasr/seeding.py
        - src/hypertasr/sim/__init__.py
        - src/hypertasr/sim/registry.py
        - src/hypertasr/stage.py
        - src/hypertasr/train/__init__.py
        - src/hypertasr/train/checkpoint.py
        - src/hypertasr/train/distributed.py
        - src/hypertasr/train/live.py
        - src/hypertasr/train/loop.py
        - src/hypertasr/train/optim.py
        - src/hypertasr/train/sampling.py
      params:
        - profile
        - device
        - tasks
        - scene_bounds
        - model
        - train
        - train_augment_shift
        - train_augment_yaw_deg
        - variants.${item.variant}
        - keyposes.image_size
        - progress_encoder.latent_dim
      outs:
        - runs/train/${key}
        - runs/timing/${key}.json
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/train@${key}.json:
            cache: false
  oracle:
    # The executor's own score: every demo's ground-truth keyposes replayed on its seed
    # (keypose budget max(eval.max_keyposes, the demo's keyposes)); >= 95% per task.
    cmd: ${pins} python stages/oracle.py
    deps:
      - stages/oracle.py
      - data/demos
      - data/keyposes
      - src/hypertasr/__init__.py
      - src/hypertasr/config
      - src/hypertasr/encoders/__init__.py
      - src/hypertasr/encoders/language.py
      - src/hypertasr/errors.py
      - src/hypertasr/eval/__init__.py
      - src/hypertasr/eval/checks.py
      - src/hypertasr/eval/dispatch.py
      - src/hypertasr/eval/executor.py
      - src/hypertasr/eval/interface.py
      - src/hypertasr/eval/local_backend.py
      - src/hypertasr/eval/maniskill_env.py
      - src/hypertasr/eval/metrics.py
      - src/hypertasr/eval/oracle.py
      - src/hypertasr/eval/pool.py
      - src/hypertasr/eval/ray_backend.py
      - src/hypertasr/eval/records.py
      - src/hypertasr/eval/runner.py
      - src/hypertasr/geometry.py
      - src/hypertasr/io
      - src/hypertasr/models/__init__.py
      - src/hypertasr/models/variants.py
      - src/hypertasr/pipeline/__init__.py
      - src/hypertasr/pipeline/oracle.py
      - src/hypertasr/sim/__init__.py
      - src/hypertasr/sim/base.py
      - src/hypertasr/sim/brdf_lut.py
      - src/hypertasr/sim/brdf_lut_512.npz
      - src/hypertasr/sim/colors.py
      - src/hypertasr/sim/make.py
      - src/hypertasr/sim/registry.py
      - src/hypertasr/sim/tasks
      - src/hypertasr/stage.py
    params:
      - profile
      - tasks
      - eval.max_keyposes
      - keyposes.image_size
    outs:
      - runs/oracle:  # metrics.json, episodes.csv: committed (the report reads them)
          cache: false
      - runs/timing/oracle.csv
    metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
      - runs/timing/stages/oracle.json:
          cache: false
  eval:
    foreach: ${train_runs.runs}  # <variant>-<seed>: {variant, seed}
    do:
      cmd: ${pins} python stages/eval.py --run ${key}
      deps:
        - stages/eval.py
        - runs/train/${key}
        - data/language
        - data/encoders/backbone
        - data/encoders/progress_encoder
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/augment.py
        - src/hypertasr/data/bounds.py
        - src/hypertasr/data/dataset.py
        - src/hypertasr/devices.py
        - src/hypertasr/encoders/__init__.py
        - src/hypertasr/encoders/backbone.py
        - src/hypertasr/encoders/frozen.py
        - src/hypertasr/encoders/language.py
        - src/hypertasr/encoders/store.py
        - src/hypertasr/encoders/vae.py
        - src/hypertasr/errors.py
        - src/hypertasr/eval/__init__.py
        - src/hypertasr/eval/checks.py
        - src/hypertasr/eval/dispatch.py
        - src/hypertasr/eval/executor.py
        - src/hypertasr/eval/interface.py
        - src/hypertasr/eval/local_backend.py
        - src/hypertasr/eval/maniskill_env.py
        - src/hypertasr/eval/metrics.py
        - src/hypertasr/eval/policy_adapter.py
        - src/hypertasr/eval/pool.py
        - src/hypertasr/eval/ray_backend.py
        - src/hypertasr/eval/records.py
        - src/hypertasr/eval/runner.py
        - src/hypertasr/eval/seeds.py
        - src/hypertasr/geometry.py
        - src/hypertasr/io
        - src/hypertasr/models
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/eval.py
        - src/hypertasr/sim/__init__.py
        - src/hypertasr/sim/base.py
        - src/hypertasr/sim/brdf_lut.py
        - src/hypertasr/sim/brdf_lut_512.npz
        - src/hypertasr/sim/colors.py
        - src/hypertasr/sim/make.py
        - src/hypertasr/sim/registry.py
        - src/hypertasr/sim/tasks
        - src/hypertasr/stage.py
      params:
        - profile
        - device
        - tasks
        - eval.seeds
        - eval.episodes_per_task
        - eval.max_keyposes
        - scene_bounds
        - model
        - keyposes.image_size
        - progress_encoder.latent_dim
        - demos.seed_start
      outs:
        # metrics.json inside is what `dvc metrics show/diff` reads (top-level `metrics:`).
        - runs/eval/${key}
        - runs/timing/eval/${key}.csv
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/eval@${key}.json:
            cache: false
  offline:
    # The offline keypose metric on the held-out validation demos: no simulator, seconds per run.
    foreach: ${train_runs.runs}  # <variant>-<seed>: {variant, seed}
    do:
      cmd: ${pins} python stages/offline.py --run ${key}
      deps:
        - stages/offline.py
        - runs/train/${key}
        - data/val/keyposes
        - data/language
        - data/encoders/backbone
        - data/encoders/progress_encoder
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/augment.py
        - src/hypertasr/data/bounds.py
        - src/hypertasr/data/dataset.py
        - src/hypertasr/devices.py
        - src/hypertasr/encoders/__init__.py
        - src/hypertasr/encoders/backbone.py
        - src/hypertasr/encoders/frozen.py
        - src/hypertasr/encoders/language.py
        - src/hypertasr/encoders/store.py
        - src/hypertasr/encoders/vae.py
        - src/hypertasr/errors.py
        - src/hypertasr/eval/__init__.py
        - src/hypertasr/eval/checks.py
        - src/hypertasr/eval/executor.py
        - src/hypertasr/eval/interface.py
        - src/hypertasr/eval/maniskill_env.py
        - src/hypertasr/eval/offline.py
        - src/hypertasr/eval/policy_adapter.py
        - src/hypertasr/eval/records.py
        - src/hypertasr/eval/runner.py
        - src/hypertasr/geometry.py
        - src/hypertasr/io
        - src/hypertasr/models
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/offline.py
        - src/hypertasr/seeding.py
        - src/hypertasr/sim/__init__.py
        - src/hypertasr/sim/base.py
        - src/hypertasr/sim/brdf_lut.py
        - src/hypertasr/sim/brdf_lut_512.npz
        - src/hypertasr/sim/colors.py
        - src/hypertasr/sim/make.py
        - src/hypertasr/sim/registry.py
        - src/hypertasr/sim/tasks
        - src/hypertasr/stage.py
      params:
        - profile
        - device
        - tasks
        - offline
        - scene_bounds
        - model
        - keyposes.image_size
        - progress_encoder.latent_dim
      outs:
        - runs/offline/${key}/samples.csv
        - runs/offline/${key}/config.json
      metrics:  # `dvc metrics show` lists every run's offline hit rates (summary@ commits a copy)
        - runs/offline/${key}/metrics.json:
            cache: true
        - runs/timing/stages/offline@${key}.json:  # committed: the report's stage times
            cache: false
  summary:
    # The part of a run's outputs the report reads (train metrics and curves, eval metrics and
    # episodes, the offline metric; the rollout frames of run <report.rollout_variant>-<report.saliency_seed>), copied
    # into runs/summary/<run>/ (the train timing into runs/timing/train/) and committed
    # to git, so that `dvc repro --single-item report` rebuilds the report without the DVC cache,
    # and a DAG longer than a session can be run in parts on hosts that keep none (README).
    foreach: ${train_runs.runs}  # <variant>-<seed>: {variant, seed}
    do:
      cmd: ${pins} python stages/summary.py --run ${key}
      deps:
        - stages/summary.py
        - runs/train/${key}
        - runs/eval/${key}
        - runs/offline/${key}/metrics.json
        - runs/timing/${key}.json
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/errors.py
        - src/hypertasr/io
        - src/hypertasr/models/__init__.py
        - src/hypertasr/models/variants.py
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/summary.py
        - src/hypertasr/report/__init__.py
        - src/hypertasr/report/summary.py
        - src/hypertasr/sim/__init__.py
        - src/hypertasr/sim/registry.py
        - src/hypertasr/stage.py
      params:
        - profile
        - report.rollout_variant  # run <rollout_variant>-<saliency_seed> carries the frames
        - report.saliency_seed
      outs:
        - runs/summary/${key}:
            cache: false
        - runs/timing/train/${key}.json:  # wall clock: kept out of the summary's bytes
            cache: false
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/summary@${key}.json:
            cache: false
  saliency:
    # Attention maps (paper Figure 3) of the variants the report shows.
    foreach: ${report.saliency_variants}
    do:
      cmd: ${pins} python stages/saliency.py --variant ${item}
      deps:
        - stages/saliency.py
        - runs/train/${item}-${report.saliency_seed}
        - data/keyposes
        - data/language
        - data/encoders/backbone
        - data/encoders/progress_encoder
        - src/hypertasr/__init__.py
        - src/hypertasr/config
        - src/hypertasr/data/__init__.py
        - src/hypertasr/data/augment.py
        - src/hypertasr/data/bounds.py
        - src/hypertasr/data/dataset.py
        - src/hypertasr/devices.py
        - src/hypertasr/encoders/__init__.py
        - src/hypertasr/encoders/backbone.py
        - src/hypertasr/encoders/frozen.py
        - src/hypertasr/encoders/language.py
        - src/hypertasr/encoders/store.py
        - src/hypertasr/encoders/vae.py
        - src/hypertasr/errors.py
        - src/hypertasr/eval/__init__.py
        - src/hypertasr/eval/checks.py
        - src/hypertasr/eval/executor.py
        - src/hypertasr/eval/interface.py
        - src/hypertasr/eval/maniskill_env.py
        - src/hypertasr/eval/policy_adapter.py
        - src/hypertasr/eval/runner.py
        - src/hypertasr/eval/saliency.py
        - src/hypertasr/geometry.py
        - src/hypertasr/io
        - src/hypertasr/models
        - src/hypertasr/pipeline/__init__.py
        - src/hypertasr/pipeline/saliency.py
        - src/hypertasr/sim/__init__.py
        - src/hypertasr/sim/base.py
        - src/hypertasr/sim/brdf_lut.py
        - src/hypertasr/sim/brdf_lut_512.npz
        - src/hypertasr/sim/colors.py
        - src/hypertasr/sim/make.py
        - src/hypertasr/sim/registry.py
        - src/hypertasr/sim/tasks
        - src/hypertasr/stage.py
      params:
        - profile
        - device
        - tasks
        - scene_bounds
        - model
        - keyposes.image_size
        - progress_encoder.latent_dim
        - report.saliency_variants
        - report.saliency_tasks
        - report.saliency_episode
        - report.saliency_seed
      outs:
        - runs/saliency/${item}:  # committed to git: the report draws them
            cache: false
      metrics:  # committed: the report's stage times (a metric, so the run-cache keeps the stage)
        - runs/timing/stages/saliency@${item}.json:
            cache: false
  report:
    # Reads every run of train_runs (its summary: train metrics and curves, train timing, eval
    # metrics and episodes), the offline metrics, the oracle, the attention maps, the stage times
    # and the dataset table.
    cmd: ${pins} MPLBACKEND=Agg python stages/report.py
    deps:
      - stages/report.py
      # git-tracked inputs only (cache: false outputs), so a clone without the DVC cache can
      # rebuild the report: `dvc repro --single-item report`
      - runs/summary
      - runs/timing/train
      - runs/timing/stages
      - runs/oracle
      - runs/saliency
      - reports/tables/dataset.md
      - src/hypertasr/__init__.py
      - src/hypertasr/config
      - src/hypertasr/errors.py
      - src/hypertasr/eval/__init__.py
      - src/hypertasr/eval/interface.py
      - src/hypertasr/io
      - src/hypertasr/models/__init__.py
      - src/hypertasr/models/variants.py
      - src/hypertasr/pipeline/__init__.py
      - src/hypertasr/pipeline/report.py
      - src/hypertasr/report/__init__.py
      - src/hypertasr/report/assemble.py
      - src/hypertasr/report/builders.py
      - src/hypertasr/report/claims.py
      - src/hypertasr/report/figures.py
      - src/hypertasr/report/format.py
      - src/hypertasr/report/hyperparameters.py
      - src/hypertasr/report/page.py
      - src/hypertasr/report/paper.py
      - src/hypertasr/report/power.py
      - src/hypertasr/report/results.py
      - src/hypertasr/report/summary.py
      - src/hypertasr/report/tables.py
      - src/hypertasr/sim/__init__.py
      - src/hypertasr/sim/registry.py
      - src/hypertasr/stage.py
    params:
      - profile
      - tasks
      - train_runs
      - report
      - model
      - train
      - variants
      - keyposes.image_size
      - eval.max_keyposes
    outs:
      # Committed to git like the dataset table.  tables/compute/ holds wall-clock seconds
      # (machine-dependent bytes; the golden hash check skips it, see hypertasr.golden).
      - reports/tables/table1_success.md:
          cache: false
      - reports/tables/table1_success.tex:
          cache: false
      - reports/tables/table3_ablation.md:
          cache: false
      - reports/tables/table3_ablation.tex:
          cache: false
      - reports/tables/table9_ablation_voxel.md:
          cache: false
      - reports/tables/table9_ablation_voxel.tex:
          cache: false
      - reports/tables/table10_ablation_pointcloud.md:
          cache: false
      - reports/tables/table10_ablation_pointcloud.tex:
          cache: false
      - reports/tables/table11_length.md:
          cache: false
      - reports/tables/table11_length.tex:
          cache: false
      - reports/tables/table6_hyper_voxel.md:
          cache: false
      - reports/tables/table6_hyper_voxel.tex:
          cache: false
      - reports/tables/table7_hyper_pointcloud.md:
          cache: false
      - reports/tables/table7_hyper_pointcloud.tex:
          cache: false
      - reports/tables/claims.md:
          cache: false
      - reports/tables/claims.tex:
          cache: false
      - reports/tables/variants.md:
          cache: false
      - reports/tables/variants.tex:
          cache: false
      - reports/tables/failures.md:
          cache: false
      - reports/tables/failures.tex:
          cache: false
      - reports/tables/power.md:
          cache: false
      - reports/tables/power.tex:
          cache: false
      - reports/tables/offline.md:
          cache: false
      - reports/tables/offline.tex:
          cache: false
      - reports/tables/compute:
          cache: false
      - reports/figures:
          cache: false
      - reports/plots:
          cache: false
      - reports/index.html:
          cache: false
      - reports/README.md:
          cache: false
      - reports/metrics.json:
          cache: false

metrics:
  - reports/metrics.json
plots:
  - reports/plots/success.csv:
      title: Average success rate (%) per variant
      template: bar_horizontal
      x: success
      y: variant
  - training_loss:
      title: Training loss (dvclive curves of train@<variant>-0)
      template: linear
      x: step
      y:
        runs/summary/gnfactor-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/gnfactor_hypertasr-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/gnfactor_hypertasr_distill-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/gnfactor_hypertasr_tau-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/gnfactor_hypertasr_theta_omega-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/3dda-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/3dda_transformer-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/3dda_hypertasr-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/3dda_hypertasr_tau-0/train/live/plots/metrics/train/total.tsv: total
        runs/summary/3dda_hypertasr_theta_omega-0/train/live/plots/metrics/train/total.tsv: total
