"""The robot description (models/<robot>.toml), read in Python: the same file src/robot/ reads
(`dcmwalk robot --json` prints Rust's view; harness/tests/test_robot.py checks the two agree).
Only reading here; the checks of every field are Rust's (src/robot/).

The plants take the robot's facts from Rust's resolution of the description (`facts`: joint
order, feet order, gravity, crouch postures, base height), read in that one function."""
import json
import math
import os
import pathlib
import subprocess
import tomllib
from dataclasses import dataclass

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
    found in package_dirs() (as src/robot/ resolve_urdf)."""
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


class DescriptionError(ValueError):
    """`dcmwalk robot --json` refused the description (the message is its reason)."""


@dataclass(frozen=True)
class RobotFacts:
    """A description as Rust resolves it (`dcmwalk robot --json`, src/robot/): what the plants
    need of the robot. Joint vectors in `joint_order` (the model's: the URDF's revolute joints
    in file order); feet (sole frames) in the controller's order, right then left."""

    path: str  # the description file
    name: str
    joint_order: tuple
    feet: tuple
    gravity_m_s2: float
    base_height_flat_m: float
    total_mass_kg: float
    crouch_rad: dict  # posture -> joint angles (rad), joint_order
    raw: dict  # the whole JSON

    def crouch(self, posture):
        """Joint angles (rad, joint_order) of a crouch posture."""
        if posture not in self.crouch_rad:
            raise KeyError(f"no crouch posture {posture!r} in {self.path} (have: {', '.join(sorted(self.crouch_rad))})")
        return list(self.crouch_rad[posture])

    def gravity_w(self):
        """Gravity in world coordinates (z up), m/s^2."""
        return [0.0, 0.0, -self.gravity_m_s2]


_FACTS = {}


def facts(path=DEFAULT):
    """The description's RobotFacts, from `dcmwalk robot --robot PATH --json` (once per path and
    process; the binary: binaries.tool()). Raises DescriptionError with Rust's reason."""
    from . import binaries

    path = os.path.abspath(path)
    if path not in _FACTS:
        env = dict(os.environ, DCMWALK_PACKAGE_PATH=os.pathsep.join(package_dirs()))
        r = subprocess.run([binaries.tool(), "robot", "--robot", path, "--json"], cwd=ROOT, capture_output=True,
                           text=True, timeout=120, env=env)
        if r.returncode != 0:
            raise DescriptionError(f"dcmwalk robot {path}: {r.stderr.strip()}")
        _FACTS[path] = _facts_of(path, json.loads(r.stdout))
    return _FACTS[path]


def _feet(d, desc):
    """The sole frames, right then left: the resolved `feet` ([{frame, side, ...}], right first)
    when the JSON has them, else the description's `end_effectors.feet`."""
    feet = d.get("feet")
    if feet is None:
        return tuple(desc["end_effectors"]["feet"])
    if all(isinstance(f, dict) for f in feet):
        by_side = {f.get("side"): f["frame"] for f in feet}
        return (by_side["right"], by_side["left"]) if set(by_side) == {"right", "left"} else \
            tuple(f["frame"] for f in feet)
    return tuple(feet)


def _facts_of(path, j):
    d, desc = j["derived"], j["robot"]
    return RobotFacts(
        path=path, name=desc["name"], joint_order=tuple(d["joint_order"]), feet=_feet(d, desc),
        gravity_m_s2=float(d["gravity_m_s2"]), base_height_flat_m=float(desc["crouch"]["base_height_flat_m"]),
        total_mass_kg=float(d["total_mass_kg"]),
        crouch_rad={k: tuple(v["theta_rad"]) for k, v in d["crouch"].items()}, raw=j)
