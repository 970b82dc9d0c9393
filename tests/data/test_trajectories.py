"""Truncated or corrupt trajectory files get an error that names the file."""

import h5py
import numpy as np
import pytest

from hypertasr.data.trajectories import TrajectoryError, read_episodes


def _write(path, frames=5):
    with h5py.File(path, "w") as f:
        g = f.create_group("traj_0")
        g["actions"] = np.zeros((frames - 1, 8), dtype=np.float32)
        g.create_group("env_states").create_group("articulations")["panda"] = np.zeros((frames, 31))
        g["env_states"].create_group("actors")["cube"] = np.zeros((frames, 13))


def test_reads_valid(tmp_path):
    p = tmp_path / "trajectory.h5"
    _write(p)
    (ep,) = read_episodes(p, 1)
    assert ep.num_frames == 5 and ep.joint_velocities().shape == (5, 7)
    assert ep.gripper_open()[0]  # frame 0 is open
    assert ep.state_at(2)["actors"]["cube"].shape == (1, 13)


def test_truncated_file_names_it(tmp_path):
    p = tmp_path / "trajectory.h5"
    _write(p)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 3])
    with pytest.raises(TrajectoryError, match=str(p)):
        read_episodes(p, 1)


def test_garbage_file_names_it(tmp_path):
    p = tmp_path / "trajectory.h5"
    p.write_bytes(b"not an hdf5 file at all" * 10)
    with pytest.raises(TrajectoryError, match="trajectory.h5"):
        read_episodes(p, 1)


def test_missing_episode_names_file(tmp_path):
    p = tmp_path / "trajectory.h5"
    _write(p)
    with pytest.raises(TrajectoryError, match="trajectory.h5"):
        read_episodes(p, 2)
