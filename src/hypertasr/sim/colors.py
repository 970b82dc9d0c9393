"""Named colours of the task suite and a helper that recolours a built actor.

Colours are applied per episode to already-built actors, so a colour variation
never needs a scene reconfiguration (which is slow on the CPU simulator).
"""

from __future__ import annotations

from collections.abc import Sequence

import sapien

# RGBA in [0, 1].  Chosen to stay distinguishable at 128x128 under the default lighting.
PALETTE: dict[str, tuple[float, float, float, float]] = {
    "red": (0.85, 0.10, 0.10, 1.0),
    "green": (0.10, 0.70, 0.15, 1.0),
    "blue": (0.10, 0.25, 0.90, 1.0),
    "yellow": (0.95, 0.85, 0.10, 1.0),
    "purple": (0.55, 0.15, 0.75, 1.0),
    "orange": (1.00, 0.50, 0.05, 1.0),
    "cyan": (0.05, 0.80, 0.85, 1.0),
    "white": (0.92, 0.92, 0.92, 1.0),
}
COLOR_NAMES: tuple[str, ...] = tuple(PALETTE)


def set_actor_color(actor, rgba: Sequence[float]) -> None:
    """Set the base colour of every visual shape of a ManiSkill ``Actor`` (all sub-scenes)."""
    for obj in actor._objs:
        render_body = obj.find_component_by_type(sapien.render.RenderBodyComponent)
        if render_body is None:
            continue
        for shape in render_body.render_shapes:
            for part in shape.get_parts():
                part.material.set_base_color(list(rgba))
