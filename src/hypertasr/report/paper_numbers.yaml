# The paper's RLBench numbers (HyperTASR, CoRL 2025; /work/shared/paper/HyperTASR.tex),
# transcribed by hand.  They are a DIFFERENT BENCHMARK (RLBench/CoppeliaSim, other tasks):
# the report prints them beside ours as reference only, never compares them in a test.
# Success rates and lengths as printed (percent; keyposes).  `rows` keys are our variant
# names where the paper row corresponds to one of our variants; other rows keep the
# paper's label.  mean/std pairs are [mean, std].
benchmark: RLBench (CoppeliaSim), 10 tasks, front camera only, 20 demos per task, 5 eval seeds x 25 episodes
tasks: [close jar, open drawer, sweep to dustpan, meat off grill, turn tap, slide block, put in drawer,
        drag stick, push buttons, stack blocks]
tables:
  table1:
    label: tab:main_res
    title: "Table 1: single-view RLBench success (%), mean +- std over 5 seeds"
    rows:
      PerAct: {avg: 20.4, rank: 5.4, tasks: [[18.7, 8.2], [54.7, 18.6], [0.0, 0.0], [40.0, 17.0], [38.7, 6.8], [18.7, 13.6], [2.7, 3.3], [5.3, 5.0], [18.7, 12.4], [6.7, 1.9]]}
      gnfactor: {avg: 33.3, rank: 4.8, tasks: [[32.8, 0.6], [36.0, 0.2], [48.0, 0.3], [51.2, 0.1], [56.8, 0.3], [20.0, 1.2], [8.8, 1.3], [69.6, 0.4], [5.6, 3.7], [4.0, 4.0]]}
      Act3D: {avg: 65.3, rank: 3.1, tasks: [[52.0, 5.7], [84.0, 8.6], [80.0, 9.8], [66.7, 1.9], [64.0, 5.7], [100.0, 0.0], [54.7, 3.8], [86.7, 1.9], [64.0, 1.9], [0.0, 0.0]]}
      3dda: {avg: 79.0, rank: 1.8, tasks: [[63.2, 1.6], [88.8, 7.8], [94.4, 4.1], [84.8, 4.7], [72.8, 4.7], [94.4, 2.0], [88.8, 4.7], [98.4, 2.0], [87.2, 1.6], [17.4, 5.1]]}
      gnfactor_hypertasr: {avg: 42.6, rank: 4.5, tasks: [[32.0, 0.0], [75.2, 0.5], [66.4, 0.4], [48.8, 0.2], [54.4, 2.0], [23.2, 4.6], [22.4, 0.9], [83.2, 0.3], [17.6, 1.2], [3.2, 3.5]]}
      3dda_hypertasr: {avg: 81.3, rank: 1.4, tasks: [[68.0, 2.5], [87.2, 1.6], [98.4, 2.0], [82.4, 3.2], [85.6, 3.2], [98.4, 2.0], [89.6, 6.5], [100.0, 0.0], [92.0, 0.0], [11.2, 1.6]]}
  table3:
    label: tab:ablation_table
    title: "Table 3: ablation summary, average success (%), mean +- std"
    rows:
      3dda: [79.02, 1.65]
      3dda_transformer: [79.23, 1.10]
      3dda_hypertasr: [81.28, 0.82]
      gnfactor: [33.20, 1.22]
      gnfactor_hypertasr_distill: [34.00, 2.12]
      gnfactor_hypertasr_tau: [32.24, 0.60]
      gnfactor_hypertasr_theta_omega: [36.32, 1.32]
      gnfactor_hypertasr: [42.60, 1.35]
  table9:
    label: tab:gnf_ablation
    title: "Table 9: per-task ablations, GNFactor framework, success (%) averaged over 5 seeds"
    rows:
      gnfactor: {avg: 33.3, tasks: [32.8, 36.0, 48.0, 51.2, 56.8, 20.0, 8.8, 69.6, 5.6, 4.0]}
      gnfactor_hypertasr_distill: {avg: 34.0, tasks: [29.6, 69.6, 35.2, 50.4, 44.0, 8.0, 1.6, 48.6, 43.2, 8.8]}
      gnfactor_hypertasr_tau: {avg: 32.2, tasks: [10.4, 47.2, 29.6, 34.4, 51.2, 16.8, 10.4, 92.0, 22.4, 8.0]}
      gnfactor_hypertasr_theta_omega: {avg: 36.3, tasks: [28.0, 67.2, 20.0, 60.8, 49.6, 20.0, 18.4, 78.4, 7.2, 13.6]}
      gnfactor_hypertasr: {avg: 42.6, tasks: [32.0, 75.2, 66.4, 48.8, 54.4, 23.2, 22.4, 83.2, 17.6, 3.2]}
  table10:
    label: tab:3dda_ablation
    title: "Table 10: per-task ablations, 3D Diffuser Actor framework, success (%) averaged over 5 seeds"
    rows:
      3dda: {avg: 79.0, tasks: [63.2, 88.8, 94.4, 84.8, 72.8, 94.4, 88.8, 98.4, 87.2, 17.4]}
      3dda_hypertasr_tau: {avg: 75.4, tasks: [60.8, 75.4, 88.8, 82.4, 59.2, 83.2, 80.8, 89.6, 83.2, 4.6]}
      3dda_hypertasr_theta_omega: {avg: 79.2, tasks: [66.4, 86.4, 96.8, 81.4, 79.8, 84.0, 87.2, 99.2, 89.6, 10.4]}
      3dda_hypertasr: {avg: 81.3, tasks: [68.0, 87.2, 98.4, 82.4, 85.6, 98.4, 89.6, 100.0, 92.0, 11.2]}
  table11:
    label: tab:keypose
    title: "Table 11: episode length (keyposes), averaged over 5 seeds"
    rows:
      gnfactor: {avg: 17.0, tasks: [19.4, 9.9, 16.0, 15.1, 11.0, 21.1, 16.8, 12.8, 23.8, 23.8]}
      gnfactor_hypertasr: {avg: 15.9, tasks: [19.3, 6.7, 12.1, 14.4, 11.7, 19.4, 20.7, 9.1, 21.6, 23.6]}
  table8:
    label: tab:time
    title: "Table 8: computation cost, GNFactor framework (GPU)"
    rows:
      gnfactor: {parameters_m: 64.66, s_per_1k_steps: 976.5}
      gnfactor_hypertasr: {parameters_m: 99.12, s_per_1k_steps: 844.8}
  table6:
    label: tab:hyperparam1
    title: "Table 6: GNFactor framework hyperparameters"
    rows: {training iterations: 200k, image size: 128x128x3, batch size: "1", optimizer: LAMB,
           learning rate: "0.0005", input voxel size: 100x100x100, transformer blocks: "6",
           PerceiverIO latents: "2048", language feature dim: 512 (CLIP)}
  table7:
    label: tab:hyperparm2
    title: "Table 7: 3D Diffuser Actor framework hyperparameters"
    rows: {training iterations: 800k, image size: 256x256x3, batch size: "240", optimizer: Adam,
           learning rate: "0.0001", embedding dim: "120", diffusion timesteps: "100",
           position:rotation loss weight: "30:20", max keyposes: "25"}
