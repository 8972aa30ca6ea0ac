"""Terrain of the plant: flat ground, and the stairs layout of shared/docs/facts.md "Stairs".

`stairs_layout()` is a plain function of its parameters (change the layout there, in one
place); `build_terrain()` turns a layout into pybullet bodies.
"""
from dataclasses import dataclass

# Tread height (mm) under footstep k = 1..15: k=1 ground (a box there would overlap the same
# foot's initial footprint), k=2..7 up 20..120, k=8 level at 120, k=9..13 down 100..20,
# k=14, 15 ground. Footstep 16 brings the feet together at 1.05 m on the ground.
STAIRS_HEIGHTS_MM = (0, 20, 40, 60, 80, 100, 120, 120, 100, 80, 60, 40, 20, 0, 0)


@dataclass(frozen=True)
class Box:
    """A static box standing on the ground: footstep k, the foot that steps on it, centre, half extents (m)."""

    k: int
    foot: str
    center: tuple
    half_extents: tuple


def footstep_foot(k: int, first_foot: str = "right") -> str:
    """Foot of footstep k (k = 1 is the first step): feet alternate, `first_foot` starts."""
    other = "left" if first_foot == "right" else "right"
    return first_foot if k % 2 == 1 else other


def stairs_layout(
    step_length=0.07,
    heights_mm=STAIRS_HEIGHTS_MM,
    box_size=(0.10, 0.10),
    box_ahead=0.009,
    box_y=0.05,
    first_foot="right",
):
    """Boxes of the stairs: footstep k at x = step_length·k, one box per footstep with a
    positive tread height, centred `box_ahead` ahead of the footstep (the sole rectangle is
    centred 9 mm ahead of the sole frame) at y = -box_y (right foot) / +box_y (left foot)."""
    boxes = []
    for i, h_mm in enumerate(heights_mm):
        k = i + 1
        if h_mm <= 0:
            continue
        foot = footstep_foot(k, first_foot)
        h = h_mm * 1e-3
        y = -box_y if foot == "right" else box_y
        boxes.append(
            Box(k, foot, (step_length * k + box_ahead, y, h / 2), (box_size[0] / 2, box_size[1] / 2, h / 2))
        )
    return boxes


def build_terrain(p, cid, scenario: str, friction: float, layout=None):
    """Ground plane (+ stairs boxes for `scenario == "stairs"`), all with `lateralFriction =
    friction`, restitution 0. Returns the body ids. Bullet multiplies both bodies' friction
    coefficients: the plant gives the feet 1.0, so the effective friction is `friction`."""
    ids = []
    plane_col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    ids.append(p.createMultiBody(0, plane_col, -1, [0, 0, 0], physicsClientId=cid))
    if scenario == "stairs":
        for b in layout if layout is not None else stairs_layout():
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=b.half_extents, physicsClientId=cid)
            vis = p.createVisualShape(
                p.GEOM_BOX, halfExtents=b.half_extents, rgbaColor=[0.6, 0.6, 0.7, 1], physicsClientId=cid
            )
            ids.append(p.createMultiBody(0, col, vis, list(b.center), physicsClientId=cid))
    elif scenario != "flat":
        raise ValueError(f"unknown scenario {scenario!r} (flat | stairs)")
    for body in ids:
        p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.0, physicsClientId=cid)
    return ids
