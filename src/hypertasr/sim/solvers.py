"""Scripted motion-planning solvers that also record their own planner targets.

ManiSkill's solution modules build a ``PandaArmMotionPlanningSolver``; we swap
in ``RecordingPlanner`` for the duration of one solve, which logs each
executed planner call (a natural keypose) with the control step it ended on.
"""

from __future__ import annotations

import contextlib
import importlib
import io
from dataclasses import dataclass, field

import numpy as np
import sapien
from mani_skill.examples.motionplanning.base_motionplanner.utils import (
    compute_grasp_info_by_obb,
    get_actor_obb,
)
from mani_skill.examples.motionplanning.panda.motionplanner import PandaArmMotionPlanningSolver

from hypertasr.sim.registry import get_task

SOLUTIONS = "mani_skill.examples.motionplanning.panda.solutions"


@dataclass
class PlannerTarget:
    kind: str
    """'move' (an arm motion) or 'gripper' (open/close)."""
    step: int
    """Control step at which the call finished (frame index in the trajectory)."""
    pose: list[float] | None = None
    """Target TCP pose of a move: xyz + quaternion wxyz, world frame."""
    gripper: float = 1.0


@dataclass
class SolveResult:
    success: bool
    steps: int
    targets: list[PlannerTarget] = field(default_factory=list)
    reason: str = ""


class RecordingPlanner(PandaArmMotionPlanningSolver):
    """A Panda planner that remembers every executed target."""

    current: RecordingPlanner | None = None

    def __init__(self, *args, **kwargs):
        kwargs["vis"] = False
        kwargs["print_env_info"] = False
        super().__init__(*args, **kwargs)
        self.targets: list[PlannerTarget] = []
        RecordingPlanner.current = self

    def _record_move(self, pose, res):
        if not (isinstance(res, int) and res == -1) and not isinstance(res, dict):
            p = pose if isinstance(pose, sapien.Pose) else sapien.Pose(*pose)
            self.targets.append(
                PlannerTarget("move", self.elapsed_steps, [*map(float, p.p), *map(float, p.q)], self.gripper_state)
            )
        return res

    def move_to_pose_with_screw(self, pose, dry_run=False, refine_steps=0):
        return self._record_move(pose, super().move_to_pose_with_screw(pose, dry_run, refine_steps))

    def move_to_pose_with_RRTConnect(self, pose, dry_run=False, refine_steps=0):
        return self._record_move(pose, super().move_to_pose_with_RRTConnect(pose, dry_run, refine_steps))

    def open_gripper(self, t=6, gripper_state=None):
        res = super().open_gripper(t, gripper_state)
        self.targets.append(PlannerTarget("gripper", self.elapsed_steps, None, float(self.gripper_state)))
        return res

    def close_gripper(self, t=6, gripper_state=None):
        res = super().close_gripper(t, gripper_state)
        self.targets.append(PlannerTarget("gripper", self.elapsed_steps, None, float(self.gripper_state)))
        return res


def _grasp_pose(u, actor, closing_hint: np.ndarray | None = None) -> sapien.Pose:
    """A top-down grasp of ``actor`` closing across its oriented bounding box (as ManiSkill's
    solvers), along the box face closest to ``closing_hint`` (default: the TCP's current one)."""
    obb = get_actor_obb(actor)
    approaching = np.array([0, 0, -1])
    closing_dir = u.agent.tcp.pose.to_transformation_matrix()[0, :3, 1].cpu().numpy()
    if closing_hint is not None:
        # The gripper is symmetric: of +-hint take the one nearer the current closing axis,
        # so the wrist turns as little as possible (large turns run into joint limits).
        hint = np.asarray(closing_hint, dtype=np.float64)
        closing_dir = hint if float(hint @ closing_dir) >= 0 else -hint
    info = compute_grasp_info_by_obb(obb, approaching=approaching, target_closing=closing_dir, depth=0.025)
    return u.agent.build_grasp_pose(approaching, info["closing"], actor.pose.sp.p)


def _screw(planner: RecordingPlanner, pose: sapien.Pose, splits: int = 2) -> bool:
    """Screw-move to ``pose``; when the straight screw path has no IK solution all the way,
    go via the midpoint (deterministic, unlike a sampling planner), up to ``splits`` times."""
    if planner.move_to_pose_with_screw(pose, dry_run=True) != -1:
        return planner.move_to_pose_with_screw(pose) != -1
    if splits == 0:
        return False
    here = planner.base_env.agent.tcp.pose.sp
    mid = sapien.Pose((np.asarray(here.p) + np.asarray(pose.p)) / 2, pose.q)
    return _screw(planner, mid, splits - 1) and _screw(planner, pose, splits - 1)


def _moves(planner: RecordingPlanner, *poses: sapien.Pose) -> bool:
    return all(_screw(planner, p) for p in poses)


def _pick_and_place(planner: RecordingPlanner, u, actor, goal_xy, lift: float = 0.08, drop: float = 0.005,
                    closing_hint: np.ndarray | None = None) -> bool:
    """Grasp ``actor`` from above, carry it at ``lift`` above its grasp height to ``goal_xy``,
    lower it to ``drop`` above the grasp height (or to goal_xy[2] when given), release and back off."""
    grasp = None
    hints = [closing_hint, None] if closing_hint is not None else [None]
    for hint in hints:  # prefer the hinted grasp; fall back to the default one if it cannot be planned
        g = _grasp_pose(u, actor, hint)
        if planner.move_to_pose_with_screw(g * sapien.Pose([0, 0, -0.05]), dry_run=True) != -1:
            grasp = g
            break
    if grasp is None or not _moves(planner, grasp * sapien.Pose([0, 0, -0.05]), grasp):
        return False
    planner.close_gripper()
    if not bool(u.agent.is_grasping(actor)[0]):
        return False
    up = sapien.Pose([0, 0, lift]) * grasp
    above = sapien.Pose([goal_xy[0], goal_xy[1], up.p[2]], grasp.q)
    down = sapien.Pose([goal_xy[0], goal_xy[1], goal_xy[2] if len(goal_xy) > 2 else grasp.p[2] + drop], grasp.q)
    if not _moves(planner, up, above, down):
        return False
    planner.open_gripper()
    return _moves(planner, sapien.Pose([0, 0, 0.06]) * down)


def solve_place_cube(env, seed=None, debug=False, vis=False):
    """Grasp the cube, carry it above the target disc, lower and release."""
    env.reset(seed=seed)
    planner = RecordingPlanner(env, base_pose=env.unwrapped.agent.robot.pose)
    u = env.unwrapped
    goal = u.target_disc.pose.sp.p
    return 0 if _pick_and_place(planner, u, u.cube, goal[:2]) else -1


def solve_stack_pyramid(env, seed=None, debug=False, vis=False):
    """Place cube A beside cube B, then cube C on top of both.

    ManiSkill's own solver pushes A towards B with a closed gripper and leaves
    them too far apart on about a quarter of seeds; placing A by pick-and-place
    at 4.7 cm centre distance (within the
    6.2 cm "next to" threshold, with room for C to sit on both) succeeds far more often.
    """
    env.reset(seed=seed)
    planner = RecordingPlanner(env, base_pose=env.unwrapped.agent.robot.pose)
    u = env.unwrapped
    a, b = u.cubeA.pose.sp.p, u.cubeB.pose.sp.p
    d = a[:2] - b[:2]
    d = d / max(np.linalg.norm(d), 1e-6)
    beside = b[:2] + 0.047 * d
    # Fingers close across the A-B line, so opening them beside B cannot push B away.
    across = np.array([-d[1], d[0], 0.0])
    if not _pick_and_place(planner, u, u.cubeA, beside, closing_hint=across):
        return -1
    a = u.cubeA.pose.sp.p
    top = (a + b) / 2
    grasp_c = _grasp_pose(u, u.cubeC, across)
    # C's grasp height above the table, raised by one cube height, plus clearance.
    z = grasp_c.p[2] + 2 * float(u.cube_half_size[2]) + 0.003
    ok = _pick_and_place(planner, u, u.cubeC, (top[0], top[1], z), lift=0.12, closing_hint=across)
    return 0 if ok else -1


def _solver_fn(name: str):
    spec = get_task(name).solver
    if spec.startswith("hypertasr:"):
        return globals()[spec.split(":", 1)[1]]
    return importlib.import_module(f"{SOLUTIONS}.{spec}").solve


SETTLE_STEPS = 30


def settle(env, gripper_state: float, max_steps: int = SETTLE_STEPS) -> bool:
    """Hold the arm still for up to ``max_steps`` control steps until the task succeeds.

    Solvers end on release; a released object (a sphere in a bin) may need a
    few steps to come to rest before the success condition holds.
    """
    u = env.unwrapped
    for _ in range(max_steps + 1):
        if bool(u.evaluate()["success"][0]):
            return True
        qpos = u.agent.robot.get_qpos()[0, :7].cpu().numpy()
        env.step(np.hstack([qpos, gripper_state]))
    return False


def run_solver(env, task: str, seed: int) -> SolveResult:
    """Reset ``env`` with ``seed``, run the task's solver, and report success and targets.

    A solver that raises or finds no plan is a failed seed, never a crash.
    """
    fn = _solver_fn(task)
    mod = importlib.import_module(fn.__module__)
    original = getattr(mod, "PandaArmMotionPlanningSolver", None)
    RecordingPlanner.current = None
    reason = ""
    try:
        if original is not None:
            mod.PandaArmMotionPlanningSolver = RecordingPlanner
        with contextlib.redirect_stdout(io.StringIO()):
            res = fn(env, seed=seed, debug=False, vis=False)
        if isinstance(res, int) and res == -1:
            reason = "no plan found"
    except Exception as exc:  # a solver bug or simulator error fails this seed only
        reason = f"solver error: {type(exc).__name__}: {exc}"
    finally:
        if original is not None:
            mod.PandaArmMotionPlanningSolver = original
    u = env.unwrapped
    planner = RecordingPlanner.current
    success = False
    if not reason:
        success = settle(env, planner.gripper_state if planner else 1.0)
    if not reason and not success:
        reason = "success condition not met"
    return SolveResult(
        success=success,
        steps=int(u.elapsed_steps[0]),
        targets=list(planner.targets) if planner is not None else [],
        reason=reason,
    )
