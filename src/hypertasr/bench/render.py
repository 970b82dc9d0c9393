"""`python -m hypertasr.bench render`: what a rendering process's start costs, with the stored BRDF
table (``hypertasr.sim.brdf_lut``) and with the table svulkan2 generates itself.

Each round starts one fresh process per mode, in alternating order, under the stage pins.  A
process times its imports, the first suite env (make_env and the reset that takes its first
pictures) and a second env, and prints an md5 of every picture it took, which must agree."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

from hypertasr.bench.timing import median

_PROCESS = textwrap.dedent("""
    import hashlib, json, sys, time
    t0 = time.perf_counter()
    import hypertasr.sim.base as base
    from hypertasr.sim.make import make_env
    if sys.argv[1] == "sapien":
        base.install_brdf_lut = lambda cameras: None
    t1 = time.perf_counter()
    h = hashlib.md5()
    times = []
    for task in sys.argv[2:]:
        t = time.perf_counter()
        env = make_env(task, render=True, image_size=256)
        obs, _ = env.reset(seed=0)
        times.append(time.perf_counter() - t)
        for cam in obs["sensor_data"].values():
            h.update(cam["rgb"].numpy().tobytes())
        env.close()
    print(json.dumps({"imports": t1 - t0, "envs": times, "md5": h.hexdigest()}))
""")

MODES = {"stored": "stored table", "sapien": "svulkan2 generates it"}


def _process(mode: str, tasks: list[str]) -> dict:
    r = subprocess.run([sys.executable, "-c", _PROCESS, mode, *tasks], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def bench_first_picture(repeats: int = 3, tasks: tuple[str, ...] = ("stack_cube", "pick_cube")) -> dict[str, dict]:
    """Median seconds per mode of a process's imports, first env and second env, over ``repeats``
    interleaved rounds; prints a table and returns it."""
    runs: dict[str, list[dict]] = {m: [] for m in MODES}
    for r in range(repeats):
        for mode in (list(MODES) if r % 2 == 0 else list(reversed(MODES))):
            runs[mode].append(_process(mode, list(tasks)))
    digests = {x["md5"] for rs in runs.values() for x in rs}
    out = {m: {"imports": median([x["imports"] for x in rs]), "first_env": median([x["envs"][0] for x in rs]),
               "second_env": median([x["envs"][1] for x in rs])} for m, rs in runs.items()}
    print(f"\n[render] a rendering process's start, median of {repeats} fresh processes per mode "
          f"(first env {tasks[0]}, second {tasks[1]}, 256 px):")
    print(f"{'BRDF table':<24}{'imports s':>11}{'first env s':>13}{'second env s':>14}")
    for m, v in out.items():
        print(f"{MODES[m]:<24}{v['imports']:>11.2f}{v['first_env']:>13.2f}{v['second_env']:>14.2f}")
    saved = out["sapien"]["first_env"] - out["stored"]["first_env"]
    print(f"saved per rendering process: {saved:.2f} s; pictures "
          f"{'identical' if len(digests) == 1 else 'DIFFERENT'} across all {2 * repeats} processes")
    return out
