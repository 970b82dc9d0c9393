"""The evaluation environment on a suite task: CPU PhysX, ``pd_joint_pos``, mplib planning.

Motion (``MotionParams.planner``, default "screw_then_rrt"): a move first tries
mplib's screw planner (a straight Cartesian line in SE(3), deterministic) and
falls back to OMPL RRTConnect (a bidirectional RRT, the paper's BiRRT) only
when the line has no collision-free, joint-limit-respecting IK path.  This is
RLBench's own executor (PyRep ``Arm.get_path``: a linear path first, then
BiRRT), and it is how the demos were recorded (the solvers move by screw), so
the oracle replays the demos' paths.  "rrt_connect" plans every move with
RRTConnect alone, "screw" never falls back.

Both planners are called on ManiSkill's ``PandaArmMotionPlanningSolver``'s
``mplib.Planner`` with the arguments its ``move_to_pose_with_screw`` /
``move_to_pose_with_RRTConnect`` use, directly rather than through those
methods, because they print and return -1 on any failure, and we need the
status to tell "pose unreachable" (no IK solution) from "no plan found".

Collisions: with ``ignore_collision`` False the planner gets the scene as
seen by the front camera: the last observation's point cloud minus the robot
(by segmentation), minus points inside the gripper's own volume at the
current and at the target pose (the object in or at the gripper, the table
under a grasp's fingertips), minus the table around the robot base.  With
``ignore_collision`` True only self-collision is checked.  A path longer than
``max_path_steps`` counts as no plan.

Gripper: after the move the gripper is commanded (``gripper_steps`` control
steps when it changes, the arm holding its last path target), then the arm
holds still for ``settle_steps`` before success is checked.  "Closed" is the
task's demonstrator command (``DEMO_CLOSED_COMMAND``, -1 unless noted).

Stepping never renders (the env's obs mode is switched to "none"; rendering
every control step costs about 0.2 s at 128 px), and a control step skips what
``BaseEnv.step`` computes after the physics (``_step``).  ``observe`` takes the
front camera's picture as ManiSkill's own ``get_obs`` does, the path the keypose
stage's samples come from, for that camera alone (``front_picture``).

Determinism: mplib 0.1.1 draws IK restarts and invalid-start perturbations
from libc ``rand()`` and RRTConnect / path simplification from OMPL's global
seed generator; both are reseeded from the episode seed on every reset (see
``seed_planners``), so an episode is a function of its seed and its actions.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hypertasr.eval.interface import NO_PLAN, UNREACHABLE, MoveResult, Observation
from hypertasr.geometry import depth_to_world, quat_angle, quat_canonical, quat_to_matrix

PLANNERS = ("screw_then_rrt", "rrt_connect", "screw")

# The gripper action the demonstrator closes with, where it is not -1 (a keypose only says
# "closed").  ManiSkill's LiftPegUpright solver closes to -0.6 (finger target 0 m): the loose
# grip lets the peg, held near one end, pivot upright under gravity; at -0.8 or -1 it stays
# rigid and the oracle fails on every demo.  A firm -1 grip is needed elsewhere: at -0.6 the
# L-shaped tool of pull_cube_tool turns in the fingers when lifted (oracle 0/20).
DEMO_CLOSED_COMMAND = {"lift_peg_upright": -0.6}
DEFAULT_CLOSED_COMMAND = -1.0

# The open Panda gripper in its TCP frame (x: across the fingers' width, y: the closing
# direction, z: the approach direction), from the hand and finger meshes: (low, high) corners.
# The object being grasped or just released, and the table under a grasp's fingertips, lie in
# there; the move's start and goal configurations occupy it by definition.
GRIPPER_BOXES = (
    ((-0.011, -0.066, -0.045), (0.011, 0.066, 0.009)),  # fingers, open
    ((-0.032, -0.104, -0.129), (0.032, 0.104, -0.037)),  # hand
)


@dataclass(frozen=True)
class MotionParams:
    planner: str = "screw_then_rrt"
    """'screw_then_rrt' (straight line, else RRTConnect), 'rrt_connect' (always), or 'screw' (never RRT)."""
    rrt_time: float = 1.0
    """RRTConnect time limit per move (seconds)."""
    closed_command: float | None = None
    """Gripper action of a closed keypose (open is 1); None: the task's demonstrator grip
    (``DEMO_CLOSED_COMMAND``)."""
    joint_limit_scale: float = 0.9
    """Fraction of the Panda's joint velocity and acceleration limits paths are timed with
    (ManiSkill's planner default 0.9)."""
    max_path_steps: int = 2000
    """A path longer than this many control steps (100 s at 20 Hz) is no plan: the screw
    planner's line through a near-singular region can come back with tens of thousands."""
    gripper_steps: int = 6
    """Control steps to open or close the gripper (as the demo solvers)."""
    settle_steps: int = 10
    """Control steps the arm holds still after every keypose, before success is checked."""
    reached_position: float = 1e-3
    """A target closer than this (metres) and ``reached_angle`` is already reached: no move."""
    reached_angle: float = 1e-2
    """Radians; see ``reached_position``."""
    clear_margin: float = 0.015
    """Scene points inside the gripper's volume (``GRIPPER_BOXES``) grown by this margin (metres),
    at the current and at the target pose, are not obstacles."""
    base_clear_radius: float = 0.2
    """Table points within this xy distance of the robot base are not obstacles (they touch link 0)."""
    point_radius: float = 5e-3
    """Octree resolution of the collision cloud (metres)."""
    depth_max: float = 2.0
    """Depth beyond this is background (as the keypose stage's depth_max)."""

    def __post_init__(self):
        if self.planner not in PLANNERS:
            raise ValueError(f"unknown planner {self.planner!r}; known: {', '.join(PLANNERS)}")
        if self.closed_command is not None and not -1 <= self.closed_command < 1:
            raise ValueError(f"closed_command must be in [-1, 1), got {self.closed_command}")
        if not 0 < self.joint_limit_scale <= 1:
            raise ValueError(f"joint_limit_scale must be in (0, 1], got {self.joint_limit_scale}")
        if not self.rrt_time > 0:
            raise ValueError(f"rrt_time must be > 0, got {self.rrt_time}")
        if self.max_path_steps < 1:
            raise ValueError(f"max_path_steps must be >= 1, got {self.max_path_steps}")
        if self.gripper_steps < 1 or self.settle_steps < 0:
            raise ValueError(f"gripper_steps must be >= 1 and settle_steps >= 0, got "
                             f"{self.gripper_steps}, {self.settle_steps}")
        for name in ("reached_position", "reached_angle", "clear_margin", "base_clear_radius",
                     "point_radius", "depth_max"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


# ------------------------------------------------------------------ seeding
def _ompl_set_seed():
    import mplib  # the simulator stack loads with the first real env, not with this module (see __init__)

    libs = sorted((Path(mplib.__file__).resolve().parent.parent / "mplib.libs").glob("libompl*"))
    if not libs:
        return None
    # ompl::RNG::setSeed(std::uint_fast32_t), unsigned long on x86-64 Linux.
    fn = getattr(ctypes.CDLL(str(libs[0])), "_ZN4ompl3RNG7setSeedEm", None)
    if fn is not None:
        fn.argtypes, fn.restype = [ctypes.c_ulong], None
    return fn


_LIBC = ctypes.CDLL(None)
_OMPL_SET_SEED = None


def seed_planners(seed: int) -> bool:
    """Seed mplib's two hidden RNGs from ``seed``; returns False if OMPL's could not be reached.

    libc ``rand()`` drives mplib's IK restarts (pinocchio's random configurations);
    ``ompl::RNG::setSeed`` reseeds the generator every new OMPL sampler draws its seed from
    (OMPL 1.6 reseeds even after sampling started, with a logged error that mplib silences).
    """
    global _OMPL_SET_SEED
    if _OMPL_SET_SEED is None:
        _OMPL_SET_SEED = _ompl_set_seed() or False
    s = int(seed) % (2**31 - 1) + 1  # both RNGs reject 0
    _LIBC.srand(ctypes.c_uint(s))
    if _OMPL_SET_SEED:
        _OMPL_SET_SEED(ctypes.c_ulong(s))
        return True
    return False


def in_gripper(points: np.ndarray, pose7: np.ndarray, margin: float) -> np.ndarray:
    """(N,) bool: which of the (N, 3) world points lie in the gripper's boxes at TCP ``pose7``,
    each grown by ``margin``."""
    rot = quat_to_matrix(np.asarray(pose7[3:], dtype=np.float64))
    local = (np.asarray(points, dtype=np.float64) - pose7[:3]) @ rot  # world -> TCP frame
    out = np.zeros(len(local), dtype=bool)
    for lo, hi in GRIPPER_BOXES:
        out |= np.all((local >= np.subtract(lo, margin)) & (local <= np.add(hi, margin)), axis=1)
    return out


_VOXEL_OFFSET = 1 << 20
"""Offset that makes a voxel index non-negative in its 21 bits (``first_per_voxel``)."""


def first_per_voxel(points: np.ndarray, size: float) -> np.ndarray:
    """The first of the (N, 3) ``points`` in each voxel of edge ``size``, in their order.

    The voxel's three indices are packed into one int64 (21 bits each): a 1-D unique is about
    4x faster than ``np.unique(axis=0)`` on the rows and keeps the same first point of every
    voxel (both sort stably)."""
    key = np.floor(points / size).astype(np.int64) + _VOXEL_OFFSET
    if len(key) and (key.min() < 0 or key.max() >= 2 * _VOXEL_OFFSET):
        raise ValueError(f"points beyond +-{_VOXEL_OFFSET * size:.0f} m of the origin")
    packed = (key[:, 0] << 42) | (key[:, 1] << 21) | key[:, 2]
    _, first = np.unique(packed, return_index=True)
    return points[np.sort(first)]


def front_picture(u, camera: str) -> tuple[dict, dict]:
    """``hypertasr.sim.base.front_picture``: ``camera``'s picture alone, as ``get_obs`` gives it.
    Imported on first use, as the simulator is (see ``ManiSkillEvalEnv.__init__``)."""
    from hypertasr.sim.base import front_picture as picture

    return picture(u, camera)


# -------------------------------------------------------------- environment
class ManiSkillEvalEnv:
    """``interface.EvalEnv`` on one suite task."""

    def __init__(self, task: str, image_size: int = 128, motion: MotionParams | None = None,
                 max_steps: int = 100_000, rebuild_scene: bool = True):
        """rebuild_scene: rebuild the PhysX scene on every reset (about 0.25 s).  PhysX keeps
        contact caches across a reset's teleports, so without it an episode also depends on
        the episodes the env ran before it (seen with RRTConnect paths: the same seed ends
        about 1 cm apart)."""
        # SAPIEN and ManiSkill load here, not when this module is imported: the executor, the worker
        # pool's parent and their fake-env tests import it without starting a simulator (seconds).
        from hypertasr.sim.base import FRONT_CAMERA
        from hypertasr.sim.make import make_env

        self.task = task
        self.motion = motion or MotionParams()
        self.env = make_env(task, render=True, image_size=image_size, max_steps=max_steps)
        self.u = self.env.unwrapped
        self._camera_name = FRONT_CAMERA
        # Stepping must not render: with obs_mode 'rgbd' every env.step renders the camera
        # (about 0.2 s at 128 px on the CPU renderer); observe() renders on demand instead,
        # as the get_obs path the keypose stage renders its samples with does.
        self.u._obs_mode = "none"
        self.u._reward_mode = "none"
        self._times = {"render": 0.0, "planning": 0.0, "simulation": 0.0}
        self.closed_command = (self.motion.closed_command if self.motion.closed_command is not None
                               else DEMO_CLOSED_COMMAND.get(task, DEFAULT_CLOSED_COMMAND))
        self._gripper_open = True
        self._arm_target: np.ndarray | None = None
        self._cloud: np.ndarray | None = None
        self._cloud_step = -1
        self._solver = None
        self._robot_ids: np.ndarray | None = None
        self._rebuild = rebuild_scene
        self._built = False
        self.last_move: MoveResult | None = None

    # ------------------------------------------------------------ protocol
    def reset(self, seed: int, variation: int | None = None) -> Observation:
        from mani_skill.examples.motionplanning.panda.motionplanner import (  # see __init__: on first use
            PandaArmMotionPlanningSolver,
        )

        t = time.perf_counter()
        seed_planners(seed)
        options = {} if variation is None else {"variation": int(variation)}
        if self._rebuild and self._built:
            options["reconfigure"] = True
        self.env.reset(seed=int(seed), options=options)
        self._built = True
        robot = self.u.agent.robot
        # A fresh planner per episode: no collision cloud or planner state carries over.
        self._solver = PandaArmMotionPlanningSolver(
            self.env, debug=False, vis=False, base_pose=robot.pose, visualize_target_grasp_pose=False,
            print_env_info=False, joint_vel_limits=self.motion.joint_limit_scale,
            joint_acc_limits=self.motion.joint_limit_scale,
        )
        self._gripper_open = True
        self._arm_target = self._qpos()[:7].copy()
        self._cloud, self._cloud_step = None, -1
        if self._robot_ids is None or self._rebuild:
            names = {link.name for link in robot.links}
            self._robot_ids = np.array(
                sorted(k for k, v in self.u.segmentation_id_map.items() if getattr(v, "name", None) in names)
            )
        self._times["simulation"] += time.perf_counter() - t
        return self.observe()

    def observe(self) -> Observation:
        t = time.perf_counter()
        u = self.u
        cam, par = front_picture(u, self._camera_name)
        seg = cam["segmentation"]
        ext = np.eye(4, dtype=np.float32)
        ext[:3] = par["extrinsic_cv"][0].numpy()
        intr = par["intrinsic_cv"][0].numpy().astype(np.float32)
        depth = cam["depth"][0, ..., 0].numpy().astype(np.float32) / 1000.0
        depth = np.where(depth <= self.motion.depth_max, depth, 0.0).astype(np.float32)
        points = depth_to_world(depth, intr, ext)
        tcp = u.agent.tcp.pose
        pose = np.concatenate([tcp.p[0].numpy(), quat_canonical(tcp.q[0].numpy())]).astype(np.float32)
        observation = Observation(
            rgb=cam["rgb"][0].numpy().astype(np.uint8), depth=depth, points=points, intrinsics=intr,
            extrinsics=ext, gripper_pose=pose, gripper_open=float(self._gripper_open),
        )
        self._cloud = self._scene_cloud(points, depth > 0, seg[0, ..., 0].numpy())
        self._cloud_step = self._steps()
        self._times["render"] += time.perf_counter() - t
        return observation

    def move_to(self, pose7: np.ndarray, ignore_collision: bool) -> MoveResult:
        pose7 = np.asarray(pose7, dtype=np.float64).reshape(7)
        goal = np.concatenate([pose7[:3], quat_canonical(pose7[3:])])
        tcp = self.u.agent.tcp.pose
        here = np.concatenate([tcp.p[0].numpy(), tcp.q[0].numpy()]).astype(np.float64)
        if (np.linalg.norm(goal[:3] - here[:3]) < self.motion.reached_position
                and float(quat_angle(goal[3:], here[3:])) < self.motion.reached_angle):
            self.last_move = MoveResult(ok=True, planner="none")
            return self.last_move
        t = time.perf_counter()
        if not ignore_collision and self._cloud_step != self._steps():
            self._times["planning"] += time.perf_counter() - t
            self.observe()  # the scene changed since the last observation: look again
            t = time.perf_counter()
        try:
            plan, name, reason, detail = self._plan(goal, here, ignore_collision)
        finally:
            self._times["planning"] += time.perf_counter() - t
        if plan is None:
            self.last_move = MoveResult(ok=False, reason=reason, planner=name, detail=detail)
            return self.last_move
        path = plan["position"]
        if len(path) == 0:  # mplib's "Success" with no waypoints: the arm is at the goal's joints
            self.last_move = MoveResult(ok=True, planner="none", detail=f"{name}: empty path")
            return self.last_move
        t = time.perf_counter()
        for q in path:
            self._step(q)
        self._arm_target = np.asarray(path[-1], dtype=np.float64).copy()
        self._times["simulation"] += time.perf_counter() - t
        self.last_move = MoveResult(ok=True, planner=name, steps=len(path), detail=detail)
        return self.last_move

    def set_gripper(self, open: bool) -> None:
        t = time.perf_counter()
        if bool(open) != self._gripper_open:
            self._gripper_open = bool(open)
            for _ in range(self.motion.gripper_steps):
                self._step(self._arm_target)
        for _ in range(self.motion.settle_steps):
            self._step(self._arm_target)
        self._times["simulation"] += time.perf_counter() - t

    def success(self) -> bool:
        t = time.perf_counter()
        ok = bool(self.u.evaluate()["success"][0])
        self._times["simulation"] += time.perf_counter() - t
        return ok

    @property
    def instruction(self) -> str:
        return self.u.instruction

    @property
    def variation(self) -> int:
        return int(self.u.variation_index)

    def phase_times(self) -> dict[str, float]:
        return dict(self._times)

    def close(self) -> None:
        self.env.close()

    # ------------------------------------------------------------- helpers
    def _qpos(self) -> np.ndarray:
        return self.u.agent.robot.get_qpos()[0].cpu().numpy().astype(np.float64)

    def _steps(self) -> int:
        return int(self.u.elapsed_steps[0])

    def _step(self, arm_qpos: np.ndarray) -> None:
        """One control step: ManiSkill's ``BaseEnv.step`` without what it computes after the
        physics (``get_info``'s ``evaluate``, an empty observation, a "none" reward, the
        wrappers' truncation at ``max_steps``), none of which this env reads between keyposes:
        :meth:`success` evaluates once per keypose.  ``evaluate`` costs about as much as the
        physics and the controller together (about 0.5 ms each per step), and a suite task's
        ``evaluate`` only reads state, so the trajectory is the same to the bit
        (``tests/eval/test_maniskill_env.py`` steps both ways from one state)."""
        grip = 1.0 if self._gripper_open else self.closed_command
        self.u._step_action(np.hstack([np.asarray(arm_qpos, dtype=np.float64)[:7], grip]))
        self.u._elapsed_steps += 1

    def _scene_cloud(self, points: np.ndarray, valid: np.ndarray, seg: np.ndarray) -> np.ndarray:
        """(N, 3) obstacle points: valid pixels that are not the robot, not below the table top
        (the floor) and not the table around the robot base."""
        keep = valid & ~np.isin(seg, self._robot_ids)
        pts = points[keep].astype(np.float64)
        base = self.u.agent.robot.pose.p[0].numpy()
        near_base = (np.linalg.norm(pts[:, :2] - base[:2], axis=1) < self.motion.base_clear_radius) & (
            pts[:, 2] < base[2] + 0.02)
        pts = pts[(pts[:, 2] > -0.01) & ~near_base]
        # One point per voxel of the octree resolution: fewer points, the same obstacle.
        return first_per_voxel(pts, self.motion.point_radius)

    def _plan(self, goal: np.ndarray, here: np.ndarray, ignore_collision: bool):
        """(plan or None, planner name, failure reason, planner status)."""
        planner = self._solver.planner
        world = planner.planning_world
        use_pc = not ignore_collision
        if use_pc:
            pts = self._cloud
            pts = pts[~(in_gripper(pts, here, self.motion.clear_margin)
                        | in_gripper(pts, goal, self.motion.clear_margin))]
            use_pc = len(pts) > 0
            if use_pc:
                planner.update_point_cloud(pts, radius=self.motion.point_radius)
        # mplib's IK checks collisions with whatever the last plan call enabled: set it every time.
        world.set_use_point_cloud(use_pc)
        qpos = self._qpos()
        dt = self.u.control_timestep
        status = ""
        with contextlib.redirect_stdout(io.StringIO()):
            if self.motion.planner in ("screw_then_rrt", "screw"):
                res = self._guard(lambda: planner.plan_screw(goal, qpos.copy(), time_step=dt,
                                                             use_point_cloud=use_pc))
                status = self._status(res)
                if status == "Success":
                    return res, "screw", "", ""
            if self.motion.planner in ("screw_then_rrt", "rrt_connect"):
                world.set_use_point_cloud(use_pc)
                res = self._guard(lambda: planner.plan_qpos_to_pose(
                    goal, qpos.copy(), time_step=dt, use_point_cloud=use_pc, planning_time=self.motion.rrt_time,
                    wrt_world=True))
                rrt_status = self._status(res)
                if rrt_status == "Success":
                    return res, "rrt_connect", "", status
                status = f"{status}; {rrt_status}" if status else rrt_status
            # Tell an unreachable pose (no collision-free IK even without the scene) from a
            # reachable one the planners could not get to.
            world.set_use_point_cloud(False)
            ik_status, _ = planner.IK(planner.transform_goal_to_wrt_base(goal), qpos.copy())
            world.set_use_point_cloud(use_pc)
        reason = NO_PLAN if ik_status == "Success" else UNREACHABLE
        return None, self.motion.planner, reason, f"{status}; IK without scene: {ik_status}"

    def _status(self, res: dict) -> str:
        if res["status"] == "Success" and len(res["position"]) > self.motion.max_path_steps:
            return f"path of {len(res['position'])} steps (max_path_steps {self.motion.max_path_steps})"
        return res["status"]

    @staticmethod
    def _guard(fn) -> dict:
        try:
            return fn()
        except RuntimeError as exc:  # TOPP-RA cannot time-parameterise the path
            return {"status": f"planner error: {exc}"}
