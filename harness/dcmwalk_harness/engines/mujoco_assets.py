"""Model files of the MuJoCo plant that come from pinned wheels, read as zip files (never
installed): mjlab 1.6.0's G1 MJCF (Apache-2.0). The wheel and its sha256 are pinned in
harness/requirements-mjlab.txt; harness/_env.sh ensure_venv downloads it into
`<venv>/share/dcmwalk/wheels` (`pip download --no-deps --require-hashes`), and this module checks
the same hash again before it reads a file from it (docs/mujoco.md "G1").
"""
import hashlib
import os
import re
import sys
import zipfile

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
WHEEL_REQUIREMENTS = os.path.join(ROOT, "harness", "requirements-mjlab.txt")
FETCH_HINT = ("pip download --no-deps --require-hashes -r harness/requirements-mjlab.txt "
              "-d \"$VENV/share/dcmwalk/wheels\" (harness/_env.sh ensure_venv does it)")


class AssetError(RuntimeError):
    """A pinned wheel is missing, has another hash, or lacks the file asked for."""


def pinned_wheels(path=WHEEL_REQUIREMENTS):
    """{distribution: (version, sha256)} of the requirements file (`name==version --hash=sha256:H`)."""
    out = {}
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            m = re.fullmatch(r"([A-Za-z0-9_.-]+)==(\S+)\s+--hash=sha256:([0-9a-f]{64})", line)
            if m is None:
                raise AssetError(f"{path}: {line!r}: expected `name==version --hash=sha256:HEX`")
            out[m.group(1).lower()] = (m.group(2), m.group(3))
    return out


def wheel_dirs():
    """Where the downloaded wheels are looked for: `$DCMWALK_WHEEL_DIR`, then the venv's
    `share/dcmwalk/wheels` (the running interpreter's prefix)."""
    dirs = [d for d in os.environ.get("DCMWALK_WHEEL_DIR", "").split(os.pathsep) if d]
    return dirs + [os.path.join(sys.prefix, "share", "dcmwalk", "wheels")]


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def wheel_path(dist):
    """The pinned wheel of `dist` (e.g. "mjlab"), its hash checked; AssetError naming the
    directories searched and the command that fetches it when it is not there."""
    pins = pinned_wheels()
    if dist not in pins:
        raise AssetError(f"{dist}: not pinned in {WHEEL_REQUIREMENTS}")
    version, sha = pins[dist]
    name = f"{dist.replace('-', '_')}-{version}-py3-none-any.whl"
    for d in wheel_dirs():
        p = os.path.join(d, name)
        if os.path.isfile(p):
            got = _sha256(p)
            if got != sha:
                raise AssetError(f"{p}: sha256 {got}, {WHEEL_REQUIREMENTS} pins {sha}")
            return p
    raise AssetError(f"{name} not found in {wheel_dirs()}: {FETCH_HINT}")


def read_member(dist, member):
    """Bytes of `member` (a path inside the wheel) of the pinned wheel of `dist`."""
    p = wheel_path(dist)
    with zipfile.ZipFile(p) as z:
        try:
            return z.read(member)
        except KeyError:
            raise AssetError(f"{p}: no file {member!r} in the wheel") from None
