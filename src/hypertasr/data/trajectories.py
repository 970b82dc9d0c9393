"""Reading ManiSkill trajectory files, with errors that name the file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from hypertasr.errors import InputError

PANDA_DOF = 9
ARM_DOF = 7
ROOT_STATE = 13  # root pose (7) + linear (3) and angular (3) velocity


class TrajectoryError(InputError, RuntimeError):
    """A trajectory file that is missing, truncated or corrupt."""


@dataclass
class Episode:
    actions: np.ndarray
    """(T, 8) joint targets + gripper command (1 open, -1 closed)."""
    states: dict
    """Nested dict of (T + 1, D) arrays: ManiSkill env states, frame 0 = after reset."""

    @property
    def num_frames(self) -> int:
        return self.actions.shape[0] + 1

    def robot_state(self) -> np.ndarray:
        (arr,) = self.states["articulations"].values()
        return arr

    def joint_velocities(self) -> np.ndarray:
        """(T + 1, 7) arm joint velocities."""
        s = self.robot_state()
        return s[:, ROOT_STATE + PANDA_DOF : ROOT_STATE + PANDA_DOF + ARM_DOF]

    def joint_positions(self) -> np.ndarray:
        """(T + 1, 7) arm joint positions."""
        return self.robot_state()[:, ROOT_STATE : ROOT_STATE + ARM_DOF]

    def gripper_open(self) -> np.ndarray:
        """(T + 1,) bool: the gripper command in force at each frame (frame 0: open)."""
        cmd = self.actions[:, -1] > 0
        return np.concatenate([[True], cmd])

    def state_at(self, t: int) -> dict:
        """Env state dict of frame t, batched as set_state_dict expects."""

        def pick(d):
            return {k: pick(v) if isinstance(v, dict) else v[t : t + 1] for k, v in d.items()}

        return pick(self.states)


def _read_group(g: h5py.Group) -> dict:
    return {k: _read_group(v) if isinstance(v, h5py.Group) else v[()] for k, v in g.items()}


def read_episodes(path: str | Path, count: int) -> list[Episode]:
    """Read ``traj_0 .. traj_{count-1}`` from a ManiSkill ``.h5`` file."""
    path = Path(path)
    if not path.is_file():
        raise TrajectoryError(f"{path}: trajectory file does not exist")
    try:
        with h5py.File(path, "r") as f:
            out = []
            for i in range(count):
                g = f[f"traj_{i}"]
                ep = Episode(actions=g["actions"][()], states=_read_group(g["env_states"]))
                if ep.robot_state().shape[0] != ep.num_frames:
                    raise TrajectoryError(f"{path}: traj_{i} has inconsistent state and action lengths")
                out.append(ep)
            return out
    except TrajectoryError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise TrajectoryError(f"{path}: truncated or corrupt trajectory file ({exc})") from exc
