"""Where two demo folders part: the first step at which their env states differ, and by how much.

``python -m hypertasr demo-diff A B`` compares two ``data/demos/<task>/`` folders (the same
task and params, made on two hosts or with two settings). For each episode it reports the first
control step whose recorded env state or action is not bit-identical, which state arrays differ
there, the largest absolute difference at that step and over the whole episode, and whether the
two episodes even have the same length. Episode metadata (seeds, skipped seeds) is compared too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from hypertasr.data.trajectories import TrajectoryError, _read_group
from hypertasr.io import read_json


@dataclass
class EpisodeDiff:
    episode: str
    """h5 group name (``traj_<i>``)."""
    frames: tuple[int, int]
    """Number of state frames in A and in B."""
    first_step: int | None = None
    """First frame (0 = after reset) at which a state or action differs; None if identical."""
    arrays: list[str] = field(default_factory=list)
    """State/action arrays that differ at ``first_step``."""
    max_abs_first: float = 0.0
    """Largest absolute difference at ``first_step`` over those arrays."""
    max_abs: float = 0.0
    """Largest absolute difference over the common frames of every array."""

    @property
    def identical(self) -> bool:
        return self.first_step is None and self.frames[0] == self.frames[1]

    def describe(self) -> str:
        if self.identical:
            return f"{self.episode}: identical ({self.frames[0]} frames)"
        lens = "" if self.frames[0] == self.frames[1] else f"; lengths {self.frames[0]} vs {self.frames[1]} frames"
        if self.first_step is None:
            return f"{self.episode}: identical over the common frames{lens}"
        return (f"{self.episode}: first differs at step {self.first_step} in {', '.join(self.arrays)} "
                f"(max |diff| {self.max_abs_first:.3g} there, {self.max_abs:.3g} over the episode){lens}")


def _flatten(d: dict, prefix: str = "") -> dict[str, np.ndarray]:
    out = {}
    for k in sorted(d):
        if isinstance(d[k], dict):
            out.update(_flatten(d[k], f"{prefix}{k}/"))
        else:
            out[f"{prefix}{k}"] = np.asarray(d[k])
    return out


def _episode_arrays(f: h5py.File, ep: str) -> dict[str, np.ndarray]:
    g = f[ep]
    arrays = {"actions": np.asarray(g["actions"][()])}
    arrays.update(_flatten(_read_group(g["env_states"]), "env_states/"))
    return arrays


def _frames(arrays: dict[str, np.ndarray]) -> int:
    return max((len(v) for k, v in arrays.items() if k.startswith("env_states/")), default=0)


def _step_diff(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-step bool 'differs' over the common steps, and |a - b| per step (max over features)."""
    n = min(len(a), len(b))
    a2, b2 = a[:n].reshape(n, -1), b[:n].reshape(n, -1)
    if a2.shape != b2.shape:
        return np.ones(n, bool), np.full(n, np.inf)
    differs = ~((a2 == b2) | (np.isnan(a2.astype(float)) & np.isnan(b2.astype(float)))).all(axis=1)
    absd = np.abs(a2.astype(np.float64) - b2.astype(np.float64)).max(axis=1) if a2.size else np.zeros(n)
    return differs, absd


def diff_episode(fa: h5py.File, fb: h5py.File, ep: str) -> EpisodeDiff:
    a, b = _episode_arrays(fa, ep), _episode_arrays(fb, ep)
    d = EpisodeDiff(ep, (_frames(a), _frames(b)))
    per_array = {}
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            d.first_step = 0
            d.arrays.append(f"{name} (only in {'A' if name in a else 'B'})")
            continue
        per_array[name] = _step_diff(a[name], b[name])
    firsts = {name: int(np.argmax(diff)) for name, (diff, _) in per_array.items() if diff.any()}
    if firsts and d.first_step is None:
        d.first_step = min(firsts.values())
    if d.first_step is not None and firsts:
        d.arrays += [n for n, t in sorted(firsts.items()) if t == d.first_step]
        d.max_abs_first = max(float(per_array[n][1][d.first_step]) for n in d.arrays if n in per_array)
    if per_array:
        d.max_abs = max(float(absd.max()) if len(absd) else 0.0 for _, absd in per_array.values())
    return d


def diff_demo_folders(a: str | Path, b: str | Path) -> tuple[list[str], list[EpisodeDiff]]:
    """Metadata differences (episodes.json) and one EpisodeDiff per episode of two demo folders."""
    a, b = Path(a), Path(b)
    notes = []
    ma, mb = (read_json(p / "episodes.json") if (p / "episodes.json").is_file() else {} for p in (a, b))
    for key in ("task", "demos", "attempts", "skipped"):
        if ma.get(key) != mb.get(key):
            notes.append(f"episodes.json '{key}': {ma.get(key)!r} vs {mb.get(key)!r}")
    sa = [e.get("seed") for e in ma.get("episodes", [])]
    sb = [e.get("seed") for e in mb.get("episodes", [])]
    if sa != sb:
        notes.append(f"episode seeds: {sa} vs {sb}")
    paths = [p / "trajectory.h5" for p in (a, b)]
    for p in paths:
        if not p.is_file():
            raise TrajectoryError(f"{p}: trajectory file does not exist")
    try:
        with h5py.File(paths[0], "r") as fa, h5py.File(paths[1], "r") as fb:
            eps = sorted(set(fa) | set(fb), key=lambda s: (len(s), s))
            diffs = []
            for ep in eps:
                if ep not in fa or ep not in fb:
                    notes.append(f"{ep}: only in {'A' if ep in fa else 'B'}")
                    continue
                diffs.append(diff_episode(fa, fb, ep))
    except (OSError, KeyError, ValueError) as exc:
        raise TrajectoryError(f"{paths[0]} or {paths[1]}: truncated or corrupt trajectory file ({exc})") from exc
    return notes, diffs


def main(a: str, b: str) -> int:
    """Print the comparison; exit status 0 when identical, 1 when they differ."""
    notes, diffs = diff_demo_folders(a, b)
    print(f"A: {a}\nB: {b}")
    for line in notes:
        print(line)
    for d in diffs:
        print(d.describe())
    same = not notes and all(d.identical for d in diffs)
    print("identical" if same else f"{sum(not d.identical for d in diffs)} of {len(diffs)} episodes differ")
    return 0 if same else 1
