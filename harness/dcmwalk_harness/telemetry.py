"""Reader of the daemon's telemetry.

    python -m dcmwalk_harness.telemetry live --instance X [--every N] [--count K]
        subscribes to the iceoryx2 service dcmwalk/X/telemetry (TelemetryBlock, one per tick)
        and prints a line per N ticks: seq, t, status, support, step, DCM error, compute time.
        The reader polls (the tick does not notify); with a subscriber buffer of 4 samples it
        may skip samples, never blocks the daemon, and prints when seq crosses a multiple of N.
    python -m dcmwalk_harness.telemetry layout
        prints the Foxglove layout of docs/foxglove-layout.json (a test keeps the two equal).
    python -m dcmwalk_harness.telemetry csv FILE [--plot out.png]
        summary of a CSV or MCAP (by extension) the daemon recorded (`--telemetry FILE`
        [--telemetry-format mcap]), optionally a plot.

Exit codes: 0 done, 1 nothing received before --timeout / empty file, 2 bad arguments.
"""
import argparse
import ctypes
import math
import sys
import time

from . import ipc_types as T

SUPPORT = {T.SUPPORT_BOTH: "both", T.SUPPORT_LEFT: "left", T.SUPPORT_RIGHT: "right"}


def dcm_error_m(r_dcm_w, r_dcm_des_w):
    """The DCM tracking error of every report (m): horizontal, |(r_X - r_X^des)_xy| (what the
    papers plot; the vertical part follows the CoM height and is `dcm_error_vertical_m`).
    Arrays (or sequences) of shape (..., >= 2), world frame; returns shape (...)."""
    import numpy as np

    a, b = np.asarray(r_dcm_w, dtype=float), np.asarray(r_dcm_des_w, dtype=float)
    return np.hypot(a[..., 0] - b[..., 0], a[..., 1] - b[..., 1])


def dcm_error_vertical_m(r_dcm_w, r_dcm_des_w):
    """|z(r_X) - z(r_X^des)| (m), shape (..., 3) -> (...)."""
    import numpy as np

    return np.abs(np.asarray(r_dcm_w, dtype=float)[..., 2] - np.asarray(r_dcm_des_w, dtype=float)[..., 2])


def format_block(b) -> str:
    """One line of a TelemetryBlock."""
    e = float(dcm_error_m(list(b.r_dcm_w.v), list(b.r_dcm_des_w.v)))
    return (f"seq {b.seq} t {b.t:.3f} status {b.status} mode {b.mode} support {SUPPORT.get(b.support, b.support)} "
            f"step {b.step} dcm_err_mm {e * 1e3:.3f} com_z {b.r_com_w.v[2]:.4f} "
            f"cop_margin_mm {b.cop_margin_r * 1e3:.1f}/{b.cop_margin_l * 1e3:.1f} "
            f"compute_us {b.compute_ns / 1e3:.1f}")


def live(instance, every, count, timeout_s) -> int:
    """Prints a line per `every` ticks; stops after `count` lines (0 = never) or `timeout_s`
    without a sample."""
    from .lockstep import _block_service, _iox

    iox = _iox()
    names = T.service_names(instance)
    node = iox.NodeBuilder.new().name(iox.NodeName.new("dcmwalk-telemetry-reader")).create(iox.ServiceType.Ipc)
    node.try_cleanup_dead_nodes()
    svc = _block_service(iox, node, names["telemetry"], T.TelemetryBlock)
    sub = svc.subscriber_builder().buffer_size(T.SUBSCRIBER_BUFFER).create()
    size = ctypes.sizeof(T.TelemetryBlock)
    b = T.TelemetryBlock()
    printed, last_bucket = 0, None
    t_last = time.perf_counter()
    try:
        while count == 0 or printed < count:
            s = sub.receive()
            if s is None:
                if time.perf_counter() - t_last > timeout_s:
                    print(f"telemetry: no sample on {names['telemetry']} for {timeout_s} s", file=sys.stderr)
                    return 1 if printed == 0 else 0
                time.sleep(0.0005)
                continue
            ctypes.memmove(ctypes.addressof(b), s.payload_ptr, size)
            s.delete()
            t_last = time.perf_counter()
            bucket = b.seq // every
            if bucket != last_bucket:
                last_bucket = bucket
                print(format_block(b), flush=True)
                printed += 1
        return 0
    finally:
        sub.delete()
        del svc, node


def read_csv(path):
    """{column: numpy array} of a daemon CSV (empty cells = NaN)."""
    import numpy as np

    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [[float(x) if x else math.nan for x in ln.strip().split(",")] for ln in f if ln.strip()]
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {h: data[:, i] for i, h in enumerate(header)}


def read_mcap_messages(path, topics=None):
    """{topic: [decoded JSON message, ...]} of a daemon MCAP (all topics, or `topics`), in file
    order (= plant time order)."""
    import json

    from mcap.reader import make_reader

    out = {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(topics=topics, log_time_order=True):
            out.setdefault(channel.topic, []).append(json.loads(message.data))
    return out


def read_mcap(path):
    """The `/tick` channel of a daemon MCAP as the CSV reader's table: a numpy structured array
    with one float field per CSV column (`null` = NaN), one row per tick — what
    `np.genfromtxt(csv, names=True)` returns for the CSV of the same run."""
    import json

    import numpy as np
    from mcap.reader import make_reader

    cols, rows = None, []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, _channel, message in reader.iter_messages(topics=["/tick"], log_time_order=True):
            if cols is None:
                cols = list(json.loads(schema.data)["properties"])
            m = json.loads(message.data)
            rows.append(tuple(math.nan if m.get(c) is None else float(m[c]) for c in cols))
    if cols is None:
        raise ValueError(f"{path}: no /tick messages")
    return np.array(rows, dtype=[(c, "f8") for c in cols])


def read_table(path):
    """Telemetry table of a CSV or MCAP file (by extension), structured array with the CSV
    column names."""
    import numpy as np

    if str(path).endswith(".mcap"):
        return read_mcap(path)
    return np.genfromtxt(path, delimiter=",", names=True, missing_values="", filling_values=np.nan)


def csv_summary(d) -> dict:
    """Figures of a recorded run."""
    import numpy as np

    n = len(d["seq"])
    e = dcm_error_m(np.stack([d["dcm_x"], d["dcm_y"]], axis=-1), np.stack([d["dcm_des_x"], d["dcm_des_y"]], axis=-1))
    status = d["status"]
    faulted = np.nonzero(status != 0)[0]

    def nanmin(x):
        return float(np.nanmin(x)) if np.isfinite(x).any() else None

    def nanmax(x):
        return float(np.nanmax(x)) if np.isfinite(x).any() else None

    c = d["compute_us"]
    return {
        "ticks": n,
        "t_end_s": float(d["t"][-1]) if n else 0.0,
        "final_step": int(d["step"][-1]) if n else 0,
        "finished": bool(d["finished"][-1]) if n else False,
        "faulted_ticks": int(len(faulted)),
        "first_fault_seq": int(d["seq"][faulted[0]]) if len(faulted) else None,
        "first_fault_code": int(status[faulted[0]]) if len(faulted) else 0,
        "dcm_err_max_mm": float(e.max() * 1e3) if n else None,
        "dcm_err_rms_mm": float(np.sqrt(np.mean(e**2)) * 1e3) if n else None,
        "cop_margin_min_mm": nanmin(np.fmin(d["cop_margin_r"], d["cop_margin_l"]) * 1e3),
        "friction_max": nanmax(np.fmax(d["friction_r"], d["friction_l"])),
        "base_residual_max": nanmax(d["base_residual"]),
        "tau_max": float(np.max(np.abs(np.column_stack([d[k] for k in d if k.startswith("tau_")])))) if n else None,
        "compute_us_p50": float(np.percentile(c, 50)) if n else None,
        "compute_us_p99": float(np.percentile(c, 99)) if n else None,
        "compute_us_max": float(c.max()) if n else None,
    }


def plot(d, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = d["t"]
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for k, a in zip("xy", ax[:2]):
        a.plot(t, d[f"dcm_{k}"], label=f"DCM {k}")
        a.plot(t, d[f"dcm_des_{k}"], "--", label=f"desired DCM {k}")
        a.plot(t, d[f"vrp_ref_{k}"], ":", label=f"reference VRP {k}")
        a.set_ylabel("m")
        a.legend(loc="best", fontsize=8)
    ax[2].plot(t, d["compute_us"], lw=0.5)
    ax[2].set_ylabel("compute [us]")
    ax[2].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def _plot(title, series, y_label):
    return {"title": title, "paths": [{"value": v, "label": lab, "enabled": True, "timestampMethod": "receiveTime"}
                                      for v, lab in series],
            "showLegend": True, "legendDisplay": "floating", "showPlotValuesInLegend": False,
            "showXAxisLabels": True, "showYAxisLabels": True, "isSynced": True, "xAxisVal": "timestamp",
            "yAxisLabel": y_label, "sidebarDimension": 240}


def foxglove_layout() -> dict:
    """The Foxglove layout of a walk (docs/foxglove-layout.json; Foxglove's layout file format:
    `configById` + mosaic `layout`): the robot in 3-D (URDF from `/robot_description`, `/tf`,
    scene markers, footsteps, terrain) beside the panels of the paper's Fig. 3/4 — CoM / DCM /
    VRP x, y and z over time — the feet's normal forces, CoP margins and friction use, and the
    tick timing. `python -m dcmwalk_harness.telemetry layout` prints it."""
    lines = (("com", "CoM"), ("dcm", "DCM"), ("dcm_des", "DCM desired"), ("vrp_des", "VRP desired"),
             ("vrp_ref", "VRP reference (11)"))
    cfg = {
        "3D!robot": {
            "cameraState": {"distance": 1.2, "perspective": True, "phi": 65, "thetaOffset": 50,
                            "targetOffset": [0, 0, 0], "target": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
                            "fovy": 45, "near": 0.01, "far": 100},
            "followMode": "follow-position",
            "followTf": "base_link",
            "scene": {},
            "transforms": {},
            "topics": {t: {"visible": True} for t in ("/scene/markers", "/scene/footsteps", "/scene/terrain")},
            "layers": {
                "grid": {"visible": True, "layerId": "foxglove.Grid", "instanceId": "grid", "label": "Ground",
                         "frameId": "world", "size": 2, "divisions": 20, "lineWidth": 1, "color": "#248eff",
                         "position": [0, 0, 0], "rotation": [0, 0, 0], "order": 1},
                "urdf": {"visible": True, "layerId": "foxglove.Urdf", "instanceId": "urdf", "label": "HOAP-2",
                         "sourceType": "topic", "topic": "/robot_description", "displayMode": "auto",
                         "fallbackColor": "#c0c0c0", "order": 2},
            },
            "publish": {"type": "point", "poseTopic": "/move_base_simple/goal", "pointTopic": "/clicked_point",
                        "poseEstimateTopic": "/initialpose", "poseEstimateXDeviation": 0.5,
                        "poseEstimateYDeviation": 0.5, "poseEstimateThetaDeviation": 0.26179939},
            "imageMode": {},
        },
    }
    for a in "xyz":
        cfg[f"Plot!{a}"] = _plot(f"CoM / DCM / VRP {a} (Fig. 3/4)",
                                 [(f"/tick.{k}_{a}", f"{lab} {a}") for k, lab in lines], f"{a} [m]")
    cfg["Plot!forces"] = _plot("Foot normal forces (commanded)",
                               [("/tick.fr_fz", "right fz"), ("/tick.fl_fz", "left fz")], "N")
    cfg["Plot!margins"] = _plot("CoP margins and friction use",
                                [("/tick.cop_margin_r", "CoP margin right [m]"),
                                 ("/tick.cop_margin_l", "CoP margin left [m]"),
                                 ("/tick.friction_r", "friction use right"), ("/tick.friction_l", "friction use left")],
                                "m / ratio")
    cfg["Plot!timing"] = _plot("Tick timing", [("/tick.compute_us", "compute [us]"), ("/tick.wake_us", "wake [us]")],
                               "us")

    def column(ids):
        if len(ids) == 1:
            return ids[0]
        return {"direction": "column", "first": ids[0], "second": column(ids[1:]),
                "splitPercentage": 100 / len(ids)}

    layout = {"direction": "row", "splitPercentage": 40, "first": "3D!robot",
              "second": {"direction": "row", "splitPercentage": 50,
                         "first": column(["Plot!x", "Plot!y", "Plot!z"]),
                         "second": column(["Plot!forces", "Plot!margins", "Plot!timing"])}}
    return {"configById": cfg, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1},
            "layout": layout}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dcmwalk_harness.telemetry", description=__doc__.split("\n")[0])
    sp = ap.add_subparsers(dest="cmd", required=True)
    lv = sp.add_parser("live", help="print the live telemetry of a running daemon")
    lv.add_argument("--instance", default=T.DEFAULT_INSTANCE)
    lv.add_argument("--every", type=int, default=500, help="a line per this many ticks")
    lv.add_argument("--count", type=int, default=0, help="stop after this many lines (0 = never)")
    lv.add_argument("--timeout", type=float, default=10.0, help="s without a sample before giving up")
    cs = sp.add_parser("csv", help="summary of a recorded CSV or MCAP")
    cs.add_argument("file")
    cs.add_argument("--plot", help="write a plot (DCM, VRP, compute time) to this PNG")
    sp.add_parser("layout", help="print the Foxglove layout (docs/foxglove-layout.json)")
    args = ap.parse_args(argv)
    if args.cmd == "layout":
        import json

        print(json.dumps(foxglove_layout(), indent=1))
        return 0
    if args.cmd == "live":
        if args.every < 1:
            ap.error("--every must be >= 1")
        return live(args.instance, args.every, args.count, args.timeout)
    import json

    try:
        d = read_table(args.file) if args.file.endswith(".mcap") else read_csv(args.file)
    except ValueError as e:
        print(f"telemetry: {e}", file=sys.stderr)
        return 1
    if len(d["seq"]) == 0:
        print(f"telemetry: {args.file} has no rows", file=sys.stderr)
        return 1
    print(json.dumps(csv_summary(d), indent=1))
    if args.plot:
        plot(d, args.plot)
        print(f"telemetry: plot written to {args.plot}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
