"""The robot description (models/<robot>.toml), read in Python: the same file src/robot.rs reads
(`dcmwalk robot --json` prints Rust's view; harness/tests/test_robot.py checks the two agree).
Only reading here; the checks of every field are Rust's (src/robot.rs)."""
import math
import os
import pathlib
import tomllib

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT = os.path.join(ROOT, "models", "hoap2.toml")
MODELS = os.path.join(ROOT, "models")
PACKAGE_PREFIX = "package://"
# The descriptions of the robots of example-robot-data (docs/robots.md).
OTHER_ROBOTS = ("g1", "talos", "bolt")

_CACHE = {}


def load(path=DEFAULT):
    """The description as a dict (parsed once per path)."""
    path = os.path.abspath(path)
    if path not in _CACHE:
        with open(path, "rb") as f:
            _CACHE[path] = tomllib.load(f)
    return _CACHE[path]


def description_path(name):
    """models/<name>.toml."""
    return os.path.join(MODELS, f"{name}.toml")


def package_dirs():
    """Directories that hold `package://` packages: `$DCMWALK_PACKAGE_PATH` (`:`-separated), then
    the `share` directory of the installed example-robot-data (it holds `example-robot-data/`)."""
    dirs = [d for d in os.environ.get("DCMWALK_PACKAGE_PATH", "").split(os.pathsep) if d]
    share = example_robot_data_share()
    if share is not None:
        dirs.append(share)
    return dirs


def example_robot_data_share():
    """`<prefix>/share` of the installed example-robot-data wheel, or None when not installed."""
    from importlib import metadata

    try:
        files = metadata.files("example-robot-data") or []
    except metadata.PackageNotFoundError:
        return None
    for f in files:  # e.g. cmeel.prefix/share/example-robot-data/robots/.../x.urdf
        parts = f.parts
        if "share" in parts[:-1] and parts[parts.index("share") + 1] == "example-robot-data":
            return str(pathlib.Path(f.locate()).parents[len(parts) - parts.index("share") - 2])
    return None


def urdf_path(path=DEFAULT):
    """The description's URDF: relative to the description file, or `package://<package>/<path>`
    found in package_dirs() (as src/robot.rs resolve_urdf)."""
    urdf = load(path)["urdf"]
    if not urdf.startswith(PACKAGE_PREFIX):
        return os.path.join(os.path.dirname(os.path.abspath(path)), urdf)
    rest = urdf[len(PACKAGE_PREFIX):]
    dirs = package_dirs()
    for d in dirs:
        p = os.path.join(d, rest)
        if os.path.isfile(p):
            return p
    raise FileNotFoundError(f"{path}: `{urdf}`: no package directory holds it (searched: {dirs}; "
                            "pip install the pinned example-robot-data, harness/requirements.txt)")


def crouch_deg(posture="flat", path=DEFAULT):
    """{joint: deg} of a crouch posture (`common_deg` + the posture's own joints)."""
    c = load(path)["crouch"]
    if posture not in c["postures"]:
        raise KeyError(f"no crouch posture {posture!r} in {path} (have: {', '.join(sorted(c['postures']))})")
    return {**c["common_deg"], **c["postures"][posture]}


def crouch_rad(names, posture="flat", path=DEFAULT):
    """Joint angles (rad) of a crouch posture in the order of `names`; joints not named are 0."""
    deg = crouch_deg(posture, path)
    return [math.radians(deg.get(n, 0.0)) for n in names]


def base_height_flat_m(path=DEFAULT):
    """Base-link origin above the soles at posture `flat` (m)."""
    return load(path)["crouch"]["base_height_flat_m"]


def sole_rect(frame="r_sole", path=DEFAULT):
    """(x_min, x_max, y_min, y_max) of a contact frame's sole rectangle, in the sole frame (m)."""
    for c in load(path)["contacts"]:
        if c["frame"] == frame:
            return c["x_min_m"], c["x_max_m"], c["y_min_m"], c["y_max_m"]
    raise KeyError(f"no contact frame {frame!r} in {path}")


def friction_mu(frame="r_sole", path=DEFAULT):
    """Friction coefficient of a contact frame."""
    for c in load(path)["contacts"]:
        if c["frame"] == frame:
            return c["friction_mu"]
    raise KeyError(f"no contact frame {frame!r} in {path}")
