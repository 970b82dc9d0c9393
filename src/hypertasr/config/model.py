"""Model sizes: one frozen dataclass (params ``model``), checked by ``validate``.

The defaults are small enough for a 2-core CPU (a training step at batch 8 and
128 x 128 images well under half a second for every variant); the paper's
values are noted where they differ.  Every field says what it sizes.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from hypertasr.config.schema import checker

SCHEDULES = ("scaled_linear", "cosine")
PREDICTIONS = ("epsilon", "sample")
POSITIONS = ("relative", "absolute", "pointer", "ghost")
POINTERS = ("pointer", "ghost")
"""The pc_position choices that choose among candidate points (a pointer) plus an offset."""
ZERO_MEANS_OFF = ("pointer_radius", "voxel_image_size")
"""Numeric fields besides the loss weights where 0 is allowed: it turns the option off."""


@dataclass(frozen=True)
class ModelConfig:
    # --- inputs -------------------------------------------------------------
    scene_bounds: tuple[float, ...] = (-0.7, -0.5, 0.0, 0.3, 0.5, 1.0)
    """Workspace (x_min, y_min, z_min, x_max, y_max, z_max), metres, world frame."""
    image_size: int = 128
    """Square image resolution the model is built for and reads (``Params.model_config`` sets it:
    ``keyposes.image_size``, or ``voxel_image_size`` for the voxel paradigm)."""
    voxel_image_size: int = 0
    """The voxel paradigm reads the rendered images at this size (GNFactor: 128), every field at
    the same stride (``data.dataset.resize_plan``); 0 reads them as rendered.  It must divide
    ``keyposes.image_size``."""
    lang_dim: int = 384
    """Width of the frozen MiniLM embeddings (tau and language tokens)."""
    psi_dim: int = 64
    """Width of the frozen progress-encoder latent psi_t."""
    progress_steps: int = 32
    """Keypose indices the progress embedding tells apart (both paradigms; later keyposes share
    the last entry): which step of the task the policy is at."""

    # --- voxel paradigm (GNFactor-style) --------------------------------------
    voxel_size: int = 16
    """Voxels per axis V (paper: 100).  Must be divisible by 4 and by voxel_patch."""
    voxel_encoder_width: int = 16
    """Base channels of the from-scratch 3D UNet voxel encoder."""
    voxel_feature_dim: int = 32
    """Channels of the volume z_t (GNFactor: 128)."""
    voxel_patch: int = 2
    """Patch size of the Perceiver's voxel tokens (PerAct: 5)."""
    perceiver_dim: int = 64
    """Token width of the Perceiver."""
    perceiver_latents: int = 64
    """Number of Perceiver latents (paper: 2048)."""
    perceiver_layers: int = 2
    """Self-attention layers over the latents (paper: 6)."""
    perceiver_heads: int = 4
    """Attention heads of the Perceiver."""
    head_hidden: int = 128
    """Hidden width of the rotation/gripper/collision MLP head."""
    rotation_resolution_deg: float = 5.0
    """Euler-angle bin width; 5 degrees gives 72 bins per angle (PerAct/GNFactor)."""

    # --- feature distillation (GNFactor's renderer) ---------------------------
    render_rays: int = 64
    """Pixels rendered per image and step."""
    render_samples: int = 24
    """Samples along each ray, between its entry into and exit from the scene box."""
    render_hidden: int = 64
    """Hidden width of the renderer's MLP."""
    distill_weight: float = 0.01
    """Weight of the rendering (RGB + feature) loss in the total (GNFactor: 0.01)."""

    # --- point-cloud paradigm (3D-Diffuser-Actor-style) -------------------------
    pc_dim: int = 60
    """Token width of the point-cloud transformer (paper: 120)."""
    pc_heads: int = 2
    """Attention heads; pc_dim / pc_heads must be divisible by 6 (3D rotary pairs)."""
    pc_scene_layers: int = 2
    """Layers over the scene tokens (rotary self-attention + language cross-attention)."""
    pc_denoise_layers: int = 2
    """Layers of the denoiser over the action token."""
    diffusion_timesteps: int = 100
    """DDPM training timesteps (paper: 100)."""
    sampling_steps: int = 10
    """DDIM steps used by ``predict``; must divide into diffusion_timesteps."""
    position_schedule: str = "scaled_linear"
    """Noise schedule of the position (3DDA: scaled_linear)."""
    pc_position: str = "relative"
    """Point-cloud paradigm: the action's position is "relative" to the current gripper position
    (the denoiser's attention is relative too), "absolute" (3DDA's normalised world position), or
    "pointer": the denoiser's clean position is a soft choice among the scene tokens' positions
    (and the gripper's) plus a regressed offset from the chosen point, as Act3D chooses among
    points, trained with a cross-entropy towards the tokens nearest the target (needs
    diffusion_prediction "sample"; the noisy action is relative to the gripper, as "relative").
    "ghost": "pointer" whose candidates also include Act3D's ghost points, a fixed grid over
    scene_bounds (``models.ghost.GHOST_PER_AXIS`` per axis) featurised by relative attention to
    the scene, so that a target in the air or hidden from the view has a candidate near it."""
    pointer_sigma: float = 0.02
    """pc_position "pointer": width (metres) of the Gaussian over the tokens' distances to the
    target that the pointer's cross-entropy aims at."""
    pointer_vertical_weight: float = 1.0
    """pc_position "pointer": weight of the height difference in the squared distances that the
    pointer's aim is a Gaussian over (x and y weigh 1).  Below 1, a target in the air (a lift, a
    pre-grasp above an object) aims at the tokens on the surface under it, not at whichever
    tokens lie nearest it in 3D; 1 is the plain 3D distance."""
    pointer_radius: float = 0.0
    """pc_position "pointer": 0 takes the anchor as the softmax-weighted mean of every token's
    position; > 0 restricts that softmax to the tokens within this many metres of the top-scoring
    token, in training and prediction alike.  A pointer split between two cubes then anchors on
    one of them, not between them."""
    pc_token_pool: int = 1
    """Point-cloud paradigm, coarse to fine: k > 1 average-pools the backbone feature map (and the
    lifted points) by k before the scene layers, so that their self-attention and the denoiser see
    (h / k) x (w / k) tokens.  The pointer then chooses among the full-resolution tokens, each its
    projected backbone feature plus its coarse token's output, and the refine query (which reads
    the offset and the rotation) sits at the anchor among them.  Needs a pointer pc_position."""
    rotation_schedule: str = "cosine"
    """Noise schedule of the 6D rotation (3DDA: squaredcos_cap_v2, i.e. cosine)."""
    diffusion_prediction: str = "epsilon"
    """What the denoiser outputs and the L1 losses compare: "epsilon" (the noise, as 3DDA)
    or "sample" (the clean action x0, diffusers' prediction_type="sample")."""

    # --- HyperTASR --------------------------------------------------------------
    voxel_adapter_width: int = 16
    """UNet base width of the 3D adapter; 1x1 projections map z_t to it if different.
    The default profile sets 8: at V = 20 most of the adapter's cost is at full
    resolution and grows with the width, and at 16 the adapter (with its
    hypernetwork) cost more per step than a third of the whole GNFactor baseline."""
    pc_adapter_width: int = 16
    """UNet base width of the 2D adapter on backbone features."""
    cond_dim: int = 64
    """Width of the condition embedding of (tau, psi)."""
    hypernet_steps: int = 8
    """Optimisation steps K of the hypernetwork (paper: 8)."""
    hypernet_rank: int = 8
    """Rank p of each per-sample weight update U D V^T (p x p core per matrix)."""
    hypernet_hidden: int = 64
    """Hidden width of the hypernetwork's MLPs and codes."""
    hypernet_step_init: float = 0.05
    """Initial step size eta_k, relative to the init std of each tensor."""

    # --- loss weights -------------------------------------------------------------
    translation_weight: float = 1.0
    """Voxel paradigm: weight of the translation-heatmap cross-entropy."""
    offset_weight: float = 1.0
    """Voxel paradigm: weight of the L1 loss of the target's offset inside its voxel (voxel units):
    decoding to voxel centres alone costs up to half a voxel's diagonal."""
    rotation_ce_weight: float = 1.0
    """Voxel paradigm: weight of the rotation-bin cross-entropy (sum over 3 angles)."""
    position_l1_weight: float = 30.0
    """Point-cloud paradigm: weight of the position L1 (paper Table 7: 30)."""
    rotation_l1_weight: float = 20.0
    """Point-cloud paradigm: weight of the 6D rotation L1 (paper Table 7: 20)."""
    pointer_weight: float = 1.0
    """Point-cloud paradigm, pc_position "pointer": weight of the pointer's cross-entropy."""
    open_weight: float = 1.0
    """Weight of the gripper-open loss (CE for voxel, BCE for point cloud)."""
    collision_weight: float = 1.0
    """Weight of the ignore-collision loss."""

    def validate(self, key: str = "model") -> None:
        field_check = checker(key)

        def check(cond: bool, name: str, msg: str) -> None:
            field_check(cond, name, f"{msg}, got {getattr(self, name)!r}")

        b = self.scene_bounds
        check(len(b) == 6 and all(b[i] < b[i + 3] for i in range(3)), "scene_bounds",
              "must be (x_min, y_min, z_min, x_max, y_max, z_max) with min < max")
        for f in fields(self):
            if f.type not in ("int", "float"):
                continue
            if f.name.endswith("_weight") or f.name in ZERO_MEANS_OFF:  # 0: a loss weight's ablation, or off
                check(getattr(self, f.name) >= 0, f.name, "must be >= 0")
            else:
                check(getattr(self, f.name) > 0, f.name, "must be > 0")
        check(self.image_size % 8 == 0, "image_size", "must be a multiple of 8")
        check(self.voxel_size % 4 == 0 and self.voxel_size >= 12, "voxel_size",
              "must be a multiple of 4 and >= 12 (the adapter UNet halves it 3 times)")
        check(self.voxel_size % self.voxel_patch == 0, "voxel_patch", "must divide voxel_size")
        check(self.perceiver_dim % self.perceiver_heads == 0, "perceiver_heads",
              "must divide perceiver_dim")
        check(abs(360.0 / self.rotation_resolution_deg - round(360.0 / self.rotation_resolution_deg))
              < 1e-9, "rotation_resolution_deg", "must divide 360")
        check(self.pc_dim % self.pc_heads == 0 and (self.pc_dim // self.pc_heads) % 6 == 0,
              "pc_heads", "pc_dim / pc_heads must be an integer divisible by 6")
        check(self.diffusion_timesteps >= 2, "diffusion_timesteps", "must be >= 2")
        check(self.sampling_steps <= self.diffusion_timesteps, "sampling_steps",
              "must be <= diffusion_timesteps")
        check(self.position_schedule in SCHEDULES, "position_schedule", f"must be one of {SCHEDULES}")
        check(self.rotation_schedule in SCHEDULES, "rotation_schedule", f"must be one of {SCHEDULES}")
        check(self.pc_position in POSITIONS, "pc_position", f"must be one of {POSITIONS}")
        check(self.pointer_radius <= 1.0, "pointer_radius", "must be in [0, 1] metres")
        check(self.pc_token_pool == 1 or self.pc_position in POINTERS, "pc_token_pool",
              f"> 1 needs a pointer pc_position {POINTERS}")
        check(self.voxel_image_size == 0 or self.voxel_image_size % 8 == 0, "voxel_image_size",
              "must be 0 or a multiple of 8")
        check(self.diffusion_prediction in PREDICTIONS, "diffusion_prediction",
              f"must be one of {PREDICTIONS}")
        check(self.pc_position not in POINTERS or self.diffusion_prediction == "sample", "pc_position",
              f'{self.pc_position!r} predicts the clean position: it needs diffusion_prediction "sample"')
        check(self.hypernet_rank <= 32, "hypernet_rank", "must be <= 32")
