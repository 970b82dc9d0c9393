"""Keypose extraction and single-view rendering (stage ``keyposes@<task>``).

For each demo: discover keyframes (``keyframes.py``), restore the recorded env
state at the start frame and at every keyframe, render the front camera's
RGB-D, and write one training sample per (observation frame, next keyframe)
pair: observations at frames [0, k_1, ..., k_{n-1}], targets at [k_1, ..., k_n].

Sample files (one ``.npy`` per field, N samples, see docs/contracts.md):
``rgb`` (N, H, W, 3) uint8, ``depth`` (N, H, W) float32 metres, ``points``
(N, H, W, 3) float32 world frame, ``intrinsics`` (N, 3, 3), ``extrinsics``
(N, 4, 4) world -> camera (OpenCV), ``gripper_pose`` (N, 7) xyz + quaternion
**wxyz**, ``gripper_open`` (N,), ``target_pose`` (N, 7) xyz + wxyz,
``target_open`` (N,), ``target_ignore_collision`` (N,), ``episode`` (N,),
``frame`` (N,), ``keypose_index`` (N,), ``variation`` (N,).  ``meta.json`` has
the instructions, keyframes, planner targets and their agreement.

ignore-collision label (our rule; RLBench records it per waypoint): a move may
ignore collisions when the gripper is closed at its start or its end (it holds
or pushes an object) or when the gripper closes at the target (the final
approach of a grasp, which must touch the object).
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hypertasr.config import KeyposeParams
from hypertasr.data.keyframes import discover_keyframes, match_keyframes
from hypertasr.data.trajectories import read_episodes
from hypertasr.geometry import depth_to_world, quat_canonical
from hypertasr.io import read_json, write_json
from hypertasr.sim.base import FRONT_CAMERA, front_picture
from hypertasr.sim.make import make_env

log = logging.getLogger(__name__)

SAMPLE_FIELDS = (
    "rgb", "depth", "points", "intrinsics", "extrinsics", "gripper_pose", "gripper_open",
    "target_pose", "target_open", "target_ignore_collision", "episode", "frame",
    "keypose_index", "variation",
)
MATCH_TOLERANCE = 5


def ignore_collision_labels(keys: list[int], gripper_open: np.ndarray) -> np.ndarray:
    """(len(keys),) labels for the moves frame_{i-1} -> key_i (frame_{-1} = 0)."""
    starts = [0, *keys[:-1]]
    out = []
    for s, k in zip(starts, keys, strict=True):
        closes_here = bool(gripper_open[max(k - 1, 0)]) and not bool(gripper_open[k])
        out.append(float((not gripper_open[s]) or (not gripper_open[k]) or closes_here))
    return np.asarray(out, dtype=np.float32)


class FrameRenderer:
    """Restores recorded states in a rendering env and reads the front camera."""

    def __init__(self, task: str, image_size: int):
        self.env = make_env(task, render=True, image_size=image_size)

    def reset(self, seed: int) -> None:
        # The seed re-creates the variation (colours) that states do not hold.
        self.env.reset(seed=seed)

    def render(self, state: dict) -> dict[str, np.ndarray]:
        u = self.env.unwrapped
        u.set_state_dict(state)
        # the front camera alone: get_obs also renders the hand camera of the panda_wristcam tasks
        cam, par = front_picture(u, FRONT_CAMERA)
        tcp = u.agent.tcp.pose
        ext = np.eye(4, dtype=np.float32)
        ext[:3] = par["extrinsic_cv"][0].numpy()
        return dict(
            rgb=cam["rgb"][0].numpy().astype(np.uint8),
            depth=(cam["depth"][0, ..., 0].numpy().astype(np.float32) / 1000.0),
            intrinsics=par["intrinsic_cv"][0].numpy().astype(np.float32),
            extrinsics=ext,
            tcp=np.concatenate([tcp.p[0].numpy(), tcp.q[0].numpy()]).astype(np.float64),
        )

    def close(self) -> None:
        self.env.close()


def extract_keyposes(task: str, demos_dir: str | Path, params: KeyposeParams, out_dir: str | Path,
                     profile: str = "") -> dict:
    """Build the keypose samples of one task from its demos; returns the meta dict."""
    demos_dir, out_dir = Path(demos_dir), Path(out_dir)
    summary = read_json(demos_dir / "episodes.json")
    episodes_meta = summary["episodes"]
    episodes = read_episodes(demos_dir / "trajectory.h5", len(episodes_meta))

    tmp = out_dir.with_name(out_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    renderer = FrameRenderer(task, params.image_size)
    cols: dict[str, list] = {k: [] for k in SAMPLE_FIELDS}
    meta_eps, agreement = [], []
    frames_rendered = 0
    for ep_id, (ep, m) in enumerate(tqdm(list(zip(episodes, episodes_meta, strict=True)),
                                         desc=f"keyposes {task}", unit="demo")):
        g = ep.gripper_open()
        keys = discover_keyframes(g, ep.joint_velocities(), params.stop_velocity, params.stop_buffer,
                                  joint_positions=ep.joint_positions())
        planner_steps = sorted({t["step"] for t in m["planner_targets"]})
        agreement.append(match_keyframes(keys, planner_steps, MATCH_TOLERANCE))
        renderer.reset(m["seed"])
        frames = [0, *keys]
        views = [renderer.render(ep.state_at(t)) for t in frames]
        frames_rendered += len(frames)
        ign = ignore_collision_labels(keys, g)
        for i, (t_obs, t_key) in enumerate(zip(frames[:-1], keys, strict=True)):
            v, nxt = views[i], views[i + 1]
            depth = np.where(v["depth"] <= params.depth_max, v["depth"], 0.0).astype(np.float32)
            cols["rgb"].append(v["rgb"])
            cols["depth"].append(depth)
            cols["points"].append(depth_to_world(depth, v["intrinsics"], v["extrinsics"]))
            cols["intrinsics"].append(v["intrinsics"])
            cols["extrinsics"].append(v["extrinsics"])
            cols["gripper_pose"].append(_pose(v["tcp"]))
            cols["gripper_open"].append(float(g[t_obs]))
            cols["target_pose"].append(_pose(nxt["tcp"]))
            cols["target_open"].append(float(g[t_key]))
            cols["target_ignore_collision"].append(ign[i])
            cols["episode"].append(ep_id)
            cols["frame"].append(t_obs)
            cols["keypose_index"].append(i)
            cols["variation"].append(m["variation"])
        meta_eps.append(dict(episode=ep_id, seed=m["seed"], variation=m["variation"],
                             instruction=m["instruction"], keyframes=keys, planner_steps=planner_steps,
                             num_frames=ep.num_frames))
    renderer.close()

    dtypes = dict(rgb=np.uint8, episode=np.int64, frame=np.int64, keypose_index=np.int64, variation=np.int64)
    for k in SAMPLE_FIELDS:
        np.save(tmp / f"{k}.npy", np.stack(cols[k]).astype(dtypes.get(k, np.float32)))
    mean = {k: float(np.mean([a[k] for a in agreement])) for k in ("precision", "recall", "f1")}
    meta = dict(
        task=task, profile=profile, image_size=params.image_size, num_samples=len(cols["rgb"]),
        num_episodes=len(episodes), frames_rendered=frames_rendered,
        avg_keyframes=float(np.mean([len(e["keyframes"]) for e in meta_eps])),
        keyframe_agreement=dict(tolerance_frames=MATCH_TOLERANCE, **mean),
        quaternion_convention="wxyz", episodes=meta_eps,
    )
    write_json(tmp / "meta.json", meta)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.rename(out_dir)
    return meta


def _pose(p: np.ndarray) -> np.ndarray:
    return np.concatenate([p[:3], quat_canonical(p[3:])]).astype(np.float32)
