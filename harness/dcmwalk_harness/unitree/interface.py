"""The G1's low-level interface facts for the Python side, read from models/g1_dds.toml (the one
place of them, shared with dcmwalk-g1bridge): motor index per joint, rate, domain, safety.
Also the Cyclone DDS configuration that keeps a participant on the loopback interface."""
import os
import tomllib

from .. import robot as robot_description

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
DEFAULT = os.path.join(ROOT, "models", "g1_dds.toml")


def load(path=DEFAULT):
    with open(path, "rb") as f:
        d = tomllib.load(f)
    d["robot_path"] = os.path.normpath(os.path.join(os.path.dirname(path), d["robot"]))
    return d


def joint_names(cfg):
    """The joints in motor-index order (the double's own order)."""
    return [n for n, _ in sorted(cfg["motors"].items(), key=lambda kv: kv[1])]


def crouch_by_name(cfg):
    """{joint: rad} of the description's default crouch."""
    desc = robot_description.load(cfg["robot_path"])
    names = list(cfg["motors"])
    q = robot_description.crouch_rad(names, desc["default_gait"], cfg["robot_path"])
    return dict(zip(names, (float(x) for x in q)))


def cyclone_loopback_xml():
    """Cyclone DDS on `lo` only, unicast discovery to 127.0.0.1 (lo cannot multicast): nothing
    leaves the machine."""
    return ("<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
            "<NetworkInterface name=\"lo\"/></Interfaces>"
            "<AllowMulticast>false</AllowMulticast></General>"
            "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
            "<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
            "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
            "</Domain></CycloneDDS>")


def set_cyclone_loopback():
    """Must run before the first cyclonedds participant of the process."""
    os.environ["CYCLONEDDS_URI"] = cyclone_loopback_xml()
