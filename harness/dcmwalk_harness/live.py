"""`harness/live`: the running daemon's telemetry over the Foxglove WebSocket protocol.

Subscribes to the iceoryx2 service dcmwalk/<instance>/telemetry (one `TelemetryBlock` per tick,
ipc/src/blocks.rs) and serves, with foxglove-sdk's WebSocket server on 127.0.0.1 only:
- `/tick` (JSON, schema `dcmwalk.TelemetryBlock`): every field of the block, vectors as
  {x, y, z}, wrenches as {fx, fy, fz, mx, my, mz}, NaN (undefined CoP margin) as null, plus
  `compute_us`; one message per received block.
- `/scene/markers` (`foxglove.SceneUpdate`): CoM, DCM, desired DCM, desired and reference VRP
  spheres in `world`, every `--every-3d` blocks.
The block has no joint positions, so the live stream draws no robot (the MCAP file does).
Open it in Foxglove: "Open connection" → Foxglove WebSocket → ws://127.0.0.1:8765.

The reader polls (the tick does not notify) with a subscriber buffer of 4 samples: it may skip
samples and never blocks the daemon. `harness/live --help`. Exit codes: 0 done (`--duration`
or SIGINT), 1 no sample for `--timeout` s, 2 bad arguments.
"""
import argparse
import ctypes
import json
import math
import signal
import sys
import time

from . import ipc_types as T

VEC3 = {"type": "object", "properties": {k: {"type": ["number", "null"]} for k in "xyz"}}
WRENCH_KEYS = ("fx", "fy", "fz", "mx", "my", "mz")
WRENCH = {"type": "object", "properties": {k: {"type": ["number", "null"]} for k in WRENCH_KEYS}}
# Vector and wrench fields by their ctypes type, so fields added to the block are typed too.
VECTOR_FIELDS = tuple(n for n, t in T.TelemetryBlock._fields_ if t is T.Vec3)
WRENCH_FIELDS = tuple(n for n, t in T.TelemetryBlock._fields_ if t is T.Wrench)
SCALAR_FIELDS = ("seq", "t", "status", "support", "step", "mode", "cop_margin_r", "cop_margin_l", "friction_r",
                 "friction_l", "compute_ns")


def tick_schema() -> dict:
    """JSON schema of `/tick` (from the block's fields: one place per fact)."""
    props = {}
    for name, _ in T.TelemetryBlock._fields_:
        props[name] = VEC3 if name in VECTOR_FIELDS else WRENCH if name in WRENCH_FIELDS else {"type": ["number", "null"]}
    props["compute_us"] = {"type": "number"}
    return {"title": "dcmwalk.TelemetryBlock", "type": "object", "properties": props}


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def block_message(b) -> dict:
    """One TelemetryBlock as the `/tick` JSON object."""
    m = {}
    for name, _ in T.TelemetryBlock._fields_:
        v = getattr(b, name)
        if name in VECTOR_FIELDS:
            m[name] = dict(zip("xyz", map(_num, v.v)))
        elif name in WRENCH_FIELDS:
            m[name] = dict(zip(WRENCH_KEYS, map(_num, v.fm)))
        elif isinstance(v, float):
            m[name] = _num(v)
        else:
            m[name] = int(v)
    m["compute_us"] = b.compute_ns / 1e3
    return m


MARKERS = (("r_com_w", (0.0, 0.0, 0.0, 1.0)), ("r_dcm_w", (0.12, 0.47, 0.71, 1.0)),
           ("r_dcm_des_w", (0.55, 0.75, 0.95, 0.8)), ("r_vrp_des_w", (0.84, 0.15, 0.16, 1.0)),
           ("r_vrp_ref_w", (1.0, 0.5, 0.05, 0.9)))


def scene_update(b):
    """CoM / DCM / VRP spheres of one block (foxglove.SceneUpdate, frame `world`)."""
    from foxglove.messages import Color, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Vector3

    spheres = []
    for name, (r, g, bl, a) in MARKERS:
        x, y, z = getattr(b, name).v
        if not all(map(math.isfinite, (x, y, z))):
            continue
        spheres.append(SpherePrimitive(pose=Pose(position=Vector3(x=x, y=y, z=z),
                                                 orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                                       size=Vector3(x=0.015, y=0.015, z=0.015), color=Color(r=r, g=g, b=bl, a=a)))
    return SceneUpdate(entities=[SceneEntity(frame_id="world", id="markers", spheres=spheres)])


class Bridge:
    """iceoryx2 subscriber → Foxglove channels (setup opens both; `poll` forwards what arrived)."""

    def __init__(self, instance, host, port, every_3d):
        import foxglove
        from foxglove.channels import SceneUpdateChannel

        from .lockstep import _block_service, _iox

        if host not in ("127.0.0.1", "localhost", "::1"):
            raise ValueError(f"--host {host!r}: harness/live serves on the loopback interface only")
        iox = _iox()
        self.names = T.service_names(instance)
        self.node = iox.NodeBuilder.new().name(iox.NodeName.new("dcmwalk-live")).create(iox.ServiceType.Ipc)
        self.node.try_cleanup_dead_nodes()
        self.svc = _block_service(iox, self.node, self.names["telemetry"], T.TelemetryBlock)
        self.sub = self.svc.subscriber_builder().buffer_size(T.SUBSCRIBER_BUFFER).create()
        self.server = foxglove.start_server(name="dcmwalk", host=host, port=port)
        self.tick = foxglove.Channel("/tick", schema=tick_schema())
        self.markers = SceneUpdateChannel("/scene/markers")
        self.every_3d = every_3d
        self.block = T.TelemetryBlock()
        self.size = ctypes.sizeof(T.TelemetryBlock)
        self.forwarded = 0

    @property
    def port(self):
        return self.server.port

    def poll(self) -> int:
        """Forwards every sample waiting; returns how many."""
        n = 0
        b = self.block
        while True:
            s = self.sub.receive()
            if s is None:
                return n
            ctypes.memmove(ctypes.addressof(b), s.payload_ptr, self.size)
            s.delete()
            ns = int(round(b.t * 1e9)) if math.isfinite(b.t) and b.t > 0 else 0
            self.tick.log(json.dumps(block_message(b)), log_time=ns)
            if self.forwarded % self.every_3d == 0:
                self.markers.log(scene_update(b), log_time=ns)
            self.forwarded += 1
            n += 1

    def close(self):
        self.server.stop()
        self.sub.delete()
        del self.svc, self.node


def build_parser():
    ap = argparse.ArgumentParser(prog="harness/live", description=__doc__.split("\n")[0])
    ap.add_argument("--instance", default=T.DEFAULT_INSTANCE, help="the daemon's ipc.instance")
    ap.add_argument("--host", default="127.0.0.1", help="loopback address to serve on (127.0.0.1 or ::1)")
    ap.add_argument("--port", type=int, default=8765, help="WebSocket port (0 = any free port, printed)")
    ap.add_argument("--every-3d", type=int, default=10, help="a /scene/markers message per this many blocks")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0 = never)")
    ap.add_argument("--timeout", type=float, default=0.0,
                    help="give up (exit 1) when no sample came for this many seconds (0 = wait forever)")
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if a.every_3d < 1:
        ap.error("--every-3d must be >= 1")
    if not 0 <= a.port <= 65535:
        ap.error("--port must be in 0..65535")
    try:
        br = Bridge(a.instance, a.host, a.port, a.every_3d)
    except ValueError as e:
        ap.error(str(e))
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    print(f"live: serving {br.names['telemetry']} on ws://{a.host}:{br.port}", file=sys.stderr, flush=True)
    print(f"PORT {br.port}", flush=True)
    t0 = t_last = time.monotonic()
    code = 0
    try:
        while not stop:
            now = time.monotonic()
            if br.poll():
                t_last = now
            elif a.timeout and now - t_last > a.timeout:
                print(f"live: no sample on {br.names['telemetry']} for {a.timeout} s", file=sys.stderr)
                code = 1
                break
            if a.duration and now - t0 > a.duration:
                break
            time.sleep(0.001)
    finally:
        print(f"live: forwarded {br.forwarded} blocks", file=sys.stderr, flush=True)
        br.close()
    return code


if __name__ == "__main__":
    sys.exit(main())
