"""The task suite: one table from suite names to env ids and solvers.

Importing this module does not import SAPIEN, so params validation can check
task names before any simulator starts.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class TaskInfo:
    name: str
    env_id: str
    module: str
    """Module under hypertasr.sim.tasks that registers the env."""
    solver: str
    """ManiSkill solution module name (mani_skill.examples.motionplanning.panda.solutions.X),
    or 'hypertasr:<function>' for a solver of our own in hypertasr.sim.solvers."""
    max_steps: int = 400


TASKS: dict[str, TaskInfo] = {
    t.name: t
    for t in (
        TaskInfo("pick_cube", "HT-PickCube-v1", "pick_cube", "pick_cube"),
        TaskInfo("stack_cube", "HT-StackCube-v1", "stack_cube", "stack_cube"),
        TaskInfo("push_cube", "HT-PushCube-v1", "push_cube", "push_cube"),
        TaskInfo("pull_cube", "HT-PullCube-v1", "pull_cube", "pull_cube"),
        TaskInfo("lift_peg_upright", "HT-LiftPegUpright-v1", "lift_peg_upright", "lift_peg_upright"),
        TaskInfo("place_sphere", "HT-PlaceSphere-v1", "place_sphere", "place_sphere"),
        TaskInfo("pull_cube_tool", "HT-PullCubeTool-v1", "pull_cube_tool", "pull_cube_tool"),
        TaskInfo("stack_pyramid", "HT-StackPyramid-v1", "stack_pyramid", "hypertasr:solve_stack_pyramid", 600),
        TaskInfo("pick_size", "HT-PickSize-v1", "pick_size", "pick_cube"),
        TaskInfo("place_cube", "HT-PlaceCube-v1", "place_cube", "hypertasr:solve_place_cube"),
    )
}
TASK_NAMES: tuple[str, ...] = tuple(TASKS)


def get_task(name: str) -> TaskInfo:
    if name not in TASKS:
        raise KeyError(f"unknown task '{name}'; known tasks: {', '.join(TASK_NAMES)}")
    return TASKS[name]


def env_class(name: str):
    """The registered env class of a suite task (imports SAPIEN / ManiSkill)."""
    info = get_task(name)
    mod = importlib.import_module(f"hypertasr.sim.tasks.{info.module}")
    for obj in vars(mod).values():
        if isinstance(obj, type) and getattr(obj, "SUITE_NAME", None) == name:
            return obj
    raise LookupError(f"no env class for task '{name}' in {mod.__name__}")


def suite_instructions(tasks: Sequence[str]) -> list[str]:
    """Every variation's instruction of every task, sorted and unique (eval episodes may draw any
    variation).  Imports SAPIEN / ManiSkill."""
    return sorted({v.instruction for t in tasks for v in env_class(t).variations()})
