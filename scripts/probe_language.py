"""Whether a trained policy's first keypose follows the colour word of its instruction.

For every held-out validation sample at keypose ``--keypose`` (default 0, the move that chooses the
object) whose instruction names a palette colour, and whose image shows an object of another
palette colour, the policy predicts twice: with the sample's own instruction, and with that
instruction's first colour word and the other object's colour exchanged ("pick up the red cube"
beside a blue one becomes "pick up the blue cube").  Where every other object is named too, the
first two colour words are exchanged ("stack the red cube on the blue cube" becomes "stack the
blue cube on the red cube").  The exchanged instructions are embedded with the same
frozen MiniLM as the ``language`` stage.  Objects are found in the sample's own image: saturated
pixels above the table, each given the nearest palette hue, a colour counted with at least
``MIN_PIXELS`` pixels that lie together (``MAX_SPREAD``), at the mean position of its points.

A policy that reads the colour word moves its prediction to the newly named object.  One that
chooses the object from the scene alone (where the target usually stands, say) does not move.
Printed per run: how often the prediction lies within ``--near-cm`` (horizontally) of the object
the own instruction names; of those, how often the exchanged instruction puts it at the newly named
object; and over all samples, how often the exchange moved it less than 2 cm.  A second line counts
choices, whatever the precision: how often the object nearest the prediction (horizontally) is the
one the instruction names, with the own and with the exchanged instruction, beside what choosing
an object in view at random would get (the sum of 1 / objects found).

A diagnostic beside the ``offline@`` stage, not a stage: it reads ``params.yaml``, the validation
keyposes, the language stage's table, the frozen encoders and ``runs/train/<run>`` (or
``--runs-root``).

    python scripts/probe_language.py gnfactor_hypertasr-0 3dda-0
"""

from __future__ import annotations

import argparse
import collections
import colorsys
import json
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import rgb_to_hsv
from probe_common import ModifiedBatches, trained_policy, validation_setup
from torch import Tensor

from hypertasr.data.dataset import KeyposeDataset
from hypertasr.encoders.language import LanguageEncoder
from hypertasr.eval.offline import predict_samples
from hypertasr.sim.colors import PALETTE

NAMES = tuple(k for k in PALETTE if k != "white")
HUES = np.array([colorsys.rgb_to_hsv(*PALETTE[k][:3])[0] for k in NAMES])
WORD = re.compile(r"\b(" + "|".join(NAMES) + r")\b")
MIN_PIXELS = 16
MAX_SPREAD = 0.04
"""Metres: an object's points spread less than this (standard deviation) along x and y."""
MOVED_CM = 2.0


def exchanged(instruction: str, a: str, b: str) -> str:
    """``instruction`` with the colour words ``a`` and ``b`` exchanged."""
    return WORD.sub(lambda m: {a: b, b: a}.get(m.group(1), m.group(1)), instruction)


def objects(rgb: Tensor, points: Tensor, valid: Tensor) -> dict[str, np.ndarray]:
    """rgb (3, H, W) in [0, 1], points (3, H, W), valid (1, H, W) -> palette colour -> mean xyz."""
    hsv = rgb_to_hsv(np.clip(rgb.permute(1, 2, 0).numpy(), 0, 1))
    pts = points.permute(1, 2, 0).numpy()
    mask = valid[0].numpy() & (hsv[..., 1] > 0.45) & (pts[..., 2] > 0.001)
    d = np.abs(hsv[mask][:, 0][:, None] - HUES[None])
    label = np.minimum(d, 1 - d).argmin(1)
    found = {}
    for j, name in enumerate(NAMES):
        xyz = pts[mask][label == j]
        if len(xyz) >= MIN_PIXELS and (xyz[:, :2].std(0) < MAX_SPREAD).all():  # not the table's edge
            found[name] = xyz.mean(0)
    return found


def nearest(position: np.ndarray, objs: dict[str, np.ndarray]) -> str:
    """The colour of the object nearest ``position`` in x and y."""
    return min(objs, key=lambda c: float(np.linalg.norm(position[:2] - objs[c][:2])))


def sample_instructions(dataset: KeyposeDataset, tasks: Sequence[str], root: str) -> list[str]:
    """Each sample's instruction, from the keypose stage's ``meta.json`` and ``episode.npy``."""
    out = []
    for task in tasks:
        meta = json.loads((Path(root) / task / "meta.json").read_text())
        by_episode = {int(e["episode"]): e["instruction"] for e in meta["episodes"]}
        episodes = np.load(Path(root) / task / "episode.npy")
        if len(episodes) != len(dataset.task_range(task)):
            raise ValueError(f"{root}/{task}: {len(episodes)} samples, the dataset has {len(dataset.task_range(task))}")
        out += [by_episode[int(e)] for e in episodes]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="trained runs, <variant>-<seed> (runs/train/<run>)")
    parser.add_argument("--keypose", type=int, default=0, help="keypose index of the samples probed")
    parser.add_argument("--near-cm", type=float, default=4.0, help="horizontal distance that counts as at an object")
    parser.add_argument("--runs-root", default="runs/train",
                        help="folder of the trained runs (a development run's weights, say)")
    args = parser.parse_args()
    if args.keypose < 0 or args.near_cm <= 0:
        parser.error("--keypose must be >= 0 and --near-cm > 0")

    params, backbone, dataset = validation_setup(parser, args.runs)
    instructions = sample_instructions(dataset, params.tasks, "data/val/keyposes")
    cases = []  # (sample, task, named colour, other colour, objects, exchanged instruction)
    for task in params.tasks:
        for i in dataset.task_range(task):
            batch = dataset.get_batch([i])
            words = list(dict.fromkeys(WORD.findall(instructions[i])))
            if int(batch["progress"][0]) != args.keypose or not words:
                continue
            objs = objects(batch["rgb"][0], batch["points"][0], batch["valid"][0])
            # another object's colour; with none unnamed, the second named one (the roles exchanged)
            others = [c for c in objs if c not in words] + [c for c in words[1:] if c in objs]
            if words[0] in objs and others:
                cases.append((i, task, words[0], others[0], objs, exchanged(instructions[i], words[0], others[0])))
    if not cases:
        raise SystemExit(f"no validation sample at keypose {args.keypose} names a colour beside another object")
    text = sorted({c[5] for c in cases})
    tokens, mask, pooled = LanguageEncoder(max_length=int(dataset.get_batch([0])["lang_tokens"].shape[1])).embed(text)
    row = {s: r for r, s in enumerate(text)}
    swap = {c[0]: row[c[5]] for c in cases}

    def modify(indices: Sequence[int], batch: dict[str, Tensor]) -> dict[str, Tensor]:
        for j, i in enumerate(indices):
            if int(i) in swap:
                r = swap[int(i)]
                batch["lang_tokens"][j], batch["lang_mask"][j], batch["lang_emb"][j] = tokens[r], mask[r], pooled[r]
        return batch

    near = args.near_cm / 100
    for run in args.runs:
        policy = trained_policy(params, run, backbone, args.runs_root)
        own = predict_samples(policy, dataset, progress=False).position
        new = predict_samples(policy, ModifiedBatches(dataset, modify), progress=False).position
        per: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
        for i, task, named, other, objs, _ in cases:
            at_named = np.linalg.norm(own[i, :2] - objs[named][:2]) < near
            per[task]["cases"] += 1
            per[task]["own"] += int(at_named)
            per[task]["followed"] += int(at_named and np.linalg.norm(new[i, :2] - objs[other][:2]) < near)
            per[task]["still"] += int(100 * np.linalg.norm(new[i] - own[i]) < MOVED_CM)
            per[task]["own_choice"] += int(nearest(own[i], objs) == named)
            per[task]["new_choice"] += int(nearest(new[i], objs) == other)
            per[task]["random"] += 1 / len(objs)
        total = sum(per.values(), collections.Counter())
        print(f"{run}: {total['cases']} samples at keypose {args.keypose}; {total['own']} at the object the "
              f"instruction names, of which {total['followed']} at the newly named one once the colour words are "
              f"exchanged; {total['still']} of all moved less than {MOVED_CM:.0f} cm by the exchange", flush=True)
        print(f"  choice (the nearest object is the named one): {total['own_choice']} with the own instruction, "
              f"{total['new_choice']} with the exchanged one, of {total['cases']} each; random choice "
              f"{total['random']:.1f} each", flush=True)
        for task, c in per.items():
            print(f"  {task}: {c['cases']} samples, {c['own']} at the named object, {c['followed']} followed "
                  f"the exchange, {c['still']} unmoved")


if __name__ == "__main__":
    main()
