"""Suite tasks; importing this package registers every env with ManiSkill."""

from hypertasr.sim.tasks import (  # noqa: F401
    lift_peg_upright,
    pick_cube,
    pick_size,
    place_cube,
    place_sphere,
    pull_cube,
    pull_cube_tool,
    push_cube,
    stack_cube,
    stack_pyramid,
)
