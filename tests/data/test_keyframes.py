"""The PerAct/GNFactor keyframe heuristic on synthetic trajectories (indices worked out by hand)."""

import numpy as np

from hypertasr.data.keyframes import dedupe, discover_keyframes, match_keyframes


def _vel(moving: list[int], n: int) -> np.ndarray:
    v = np.zeros((n, 7))
    v[moving] = 1.0
    return v


def test_stop_and_last_frame():
    # frames 2-4 and 7-8 move; the arm is stopped at 0-1, 5-6 and 9.
    # t=5: first stopped frame with the gripper steady over 3..6 -> keyframe; t=6 is inside
    # the 4-frame stop buffer; t=9 is the last frame.
    keys = discover_keyframes(np.ones(10), _vel([2, 3, 4, 7, 8], 10))
    assert keys == [5, 9]


def test_gripper_change():
    g = np.array([1, 1, 1, 1, 0, 0, 0, 0, 0, 0])
    keys = discover_keyframes(g, _vel(list(range(9)), 10))
    assert keys == [4, 9]


def test_stop_buffer_blocks_repeated_stops():
    # Stopped from 4 to 12: keyframe at 4; the buffer counts down 4, 3, 2, 1, 0 over 5..8,
    # so the next stop is 9 and 10..12 are inside its buffer; 13-14 move; 15 is the last frame.
    n = 16
    keys = discover_keyframes(np.ones(n), _vel([0, 1, 2, 3, 13, 14], n))
    assert keys == [4, 9, 15]


def test_gripper_flicker_adjacent_merged():
    g = np.array([1, 1, 1, 0, 1, 1, 1, 1])
    keys = discover_keyframes(g, _vel(list(range(7)), 8))
    # raw: 3 (close), 4 (open), 7 (last); 3 and 4 are adjacent -> keep 4
    assert keys == [4, 7]


def test_start_duplicate_dropped_with_positions():
    n = 12
    vel = _vel([4, 5, 6, 7, 8, 9, 10], n)  # still at 0..3, then moves
    q = np.zeros((n, 7))
    q[4:] = np.linspace(0.1, 1.0, n - 4)[:, None]
    raw = discover_keyframes(np.ones(n), vel)
    assert raw == [2, 11]  # the heuristic flags the not-yet-moving start
    assert discover_keyframes(np.ones(n), vel, joint_positions=q) == [11]


def test_dedupe_same_configuration_keeps_later():
    g = np.ones(20, dtype=bool)
    q = np.zeros((20, 7))
    q[5:] = 1.0
    q[15:] = 2.0
    assert dedupe([5, 8, 15, 19], g, q) == [8, 19]


def test_match_keyframes():
    m = match_keyframes([10, 20, 40], [11, 30, 41], tolerance=2)
    assert m["matched"] == 2 and m["precision"] == 2 / 3 and m["recall"] == 2 / 3


def test_dedupe_merges_a_stop_into_the_gripper_change_at_the_same_pose():
    """Arrive at the grasp pose, stop (open), close: one keypose, the closed one, as when the
    gripper closes on arrival; a demo gets the same sequence either way."""
    n = 30
    q = np.zeros((n, 7))
    q[5:] = 1.0  # pre-grasp from frame 5
    q[12:] = 1.5  # grasp pose from frame 12, held while the gripper closes
    q[22:] = 2.5  # lift
    g = np.ones(n, dtype=bool)
    g[15:] = False
    assert dedupe([5, 12, 15, 19, 29], g, q) == [5, 19, 29]  # a stop at 12, open
    assert dedupe([5, 15, 19, 29], g, q) == [5, 19, 29]  # no stop on arrival


def test_dedupe_keeps_a_gripper_change_at_the_start_pose():
    q = np.zeros((20, 7))
    q[10:] = 1.0
    g = np.ones(20, dtype=bool)
    g[4:] = False  # closes before the arm moves
    assert dedupe([4, 19], g, q) == [4, 19]


def test_dedupe_keeps_a_gripper_change_after_arm_motion():
    q = np.zeros((20, 7))
    q[3:] = 1.0
    q[9:] = 1.3  # moved 0.3 rad between the stop and the change
    q[15:] = 2.0
    g = np.ones(20, dtype=bool)
    g[12:] = False
    assert dedupe([5, 12, 19], g, q) == [5, 12, 19]
