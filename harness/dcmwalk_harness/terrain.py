"""Terrain of the plant: the ground plane and the boxes of the walk's resolved plan
(`dcmwalk plan --json` "terrain", see scenarios.load_plan): the plant holds no layout rule.
"""


def build_terrain(p, cid, boxes, friction: float, unplanned=None):
    """Ground plane + one static box per `scenarios.Box`, all with `lateralFriction = friction`,
    restitution 0, + the `unplanned` terrain spec's pieces ([`build_unplanned`]). Returns the
    body ids. Bullet multiplies both bodies' friction coefficients: the plant gives the feet
    1.0, so the effective friction is `friction`."""
    ids = []
    plane_col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    ids.append(p.createMultiBody(0, plane_col, -1, [0, 0, 0], physicsClientId=cid))
    for b in boxes:
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=b.half_extents, physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=b.half_extents, rgbaColor=[0.6, 0.6, 0.7, 1],
                                  physicsClientId=cid)
        ids.append(p.createMultiBody(0, col, vis, list(b.center), physicsClientId=cid))
    for body in ids:
        p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.0, physicsClientId=cid)
    if unplanned:
        ids += build_unplanned(p, cid, unplanned, friction, ids[0])
    return ids


# Terrain the controller is not told of (`--unplanned-terrain`, issue 25's disturbance matrix):
# static boxes (and the ground plane moved) in world coordinates; the initial feet (x < the
# start of the change) stay on z = 0.
UNPLANNED_HELP = ("ground the plan does not know: step:X:DZ (from x >= X the ground DZ m higher; < 0 down), "
                  "tiles:X:AMP:SEED (from x >= X, 0.05 m square tiles of random height in [-AMP, AMP]), "
                  "slope:X:DEG (from x >= X rising at DEG degrees)")
TILE_M = 0.05
_SPAN_Y = 1.0  # half-width of every terrain piece (m)
_LENGTH = 3.0  # length beyond X (m)


def parse_unplanned(spec):
    """`spec` -> (kind, values), or ValueError naming the problem."""
    kind, _, rest = spec.partition(":")
    try:
        vals = [float(v) for v in rest.split(":")] if rest else []
    except ValueError:
        raise ValueError(f"unplanned terrain {spec!r}: values must be numbers ({UNPLANNED_HELP})") from None
    want = {"step": 2, "tiles": 3, "slope": 2}
    if kind not in want or len(vals) != want[kind]:
        raise ValueError(f"unplanned terrain {spec!r}: expected {UNPLANNED_HELP}")
    if kind == "tiles" and vals[1] < 0:
        raise ValueError(f"unplanned terrain {spec!r}: AMP must be >= 0")
    if kind == "slope" and not -30.0 <= vals[1] <= 30.0:
        raise ValueError(f"unplanned terrain {spec!r}: DEG must be within +-30")
    return kind, vals


def _box(p, cid, lo, hi, friction, orn=(0, 0, 0, 1), centre=None):
    half = [0.5 * (h - l) for l, h in zip(lo, hi)]
    c = centre if centre is not None else [0.5 * (h + l) for l, h in zip(lo, hi)]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.5, 0.6, 0.5, 1], physicsClientId=cid)
    body = p.createMultiBody(0, col, vis, list(c), list(orn), physicsClientId=cid)
    p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.0, physicsClientId=cid)
    return body


def build_unplanned(p, cid, spec, friction, plane):
    """Adds the terrain of `spec` ([`parse_unplanned`]) beside the ground plane `plane` (moved
    down when the change goes below z = 0). Returns the new body ids."""
    import math

    import numpy as np

    kind, v = parse_unplanned(spec)
    y0, y1 = -_SPAN_Y, _SPAN_Y
    if kind == "step":
        x, dz = v
        if dz >= 0:
            return [_box(p, cid, (x, y0, 0.0), (x + _LENGTH, y1, dz), friction)] if dz > 0 else []
        p.resetBasePositionAndOrientation(plane, [0, 0, dz], [0, 0, 0, 1], physicsClientId=cid)
        return [_box(p, cid, (x - _LENGTH, y0, dz), (x, y1, 0.0), friction)]
    if kind == "tiles":
        x, amp, seed = v
        if amp == 0:
            return []
        floor = -amp - 0.01
        p.resetBasePositionAndOrientation(plane, [0, 0, floor], [0, 0, 0, 1], physicsClientId=cid)
        ids = [_box(p, cid, (x - _LENGTH, y0, floor), (x, y1, 0.0), friction)]
        rng = np.random.default_rng(int(seed))
        nx, ny = int(_LENGTH / TILE_M), int(0.4 / TILE_M)
        for i in range(nx):
            for j in range(ny):
                h = float(rng.uniform(-amp, amp))
                lo = (x + i * TILE_M, -0.2 + j * TILE_M, floor)
                ids.append(_box(p, cid, lo, (lo[0] + TILE_M, lo[1] + TILE_M, h), friction))
        return ids
    x, deg = v
    a = math.radians(deg)
    thick = 0.1
    # A slab whose top surface starts at (x, 0) and rises at `deg` (pitch -deg about y).
    orn = p.getQuaternionFromEuler([0.0, -a, 0.0])
    centre = [x + 0.5 * _LENGTH * math.cos(a) + 0.5 * thick * math.sin(a), 0.0,
              0.5 * _LENGTH * math.sin(a) - 0.5 * thick * math.cos(a)]
    return [_box(p, cid, (0, y0, 0), (_LENGTH, y1, thick), friction, orn, centre)]
