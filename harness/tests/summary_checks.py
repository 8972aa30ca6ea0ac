"""The walking tests' shared check of a walk's summary.json against the joint limits (issue 24,
docs/limits.md "CI walks"): every joint's largest ratio to each named limit (`joint_limit_ratios`,
from the plant's joint motion and the daemon's commanded torque) at most 1.0
(`assert_within_joint_limits`: which limits is the caller's), or at most what the walk's own
plan allows (`assert_within_the_plans_limits`: the plan's timing-fit report)."""

SPEED_AND_TORQUE = ("velocity", "torque")


def beyond_joint_limits(summary, limits=SPEED_AND_TORQUE, bound=1.0):
    """The (joint, limit, ratio) of `summary` above `bound` for each limit in `limits`; a
    summary without the ratios is an error (the check cannot pass by reading nothing)."""
    ratios = summary.get("joint_limit_ratios")
    if not ratios:
        raise ValueError("summary has no joint_limit_ratios")
    return [(j, k, r[k]) for j, r in sorted(ratios.items()) for k in limits if r[k] > bound]


def assert_within_joint_limits(summary, limits=SPEED_AND_TORQUE):
    """Asserts every joint's ratio to each of `limits` ≤ 1.0, naming the ones beyond."""
    beyond = beyond_joint_limits(summary, limits)
    assert not beyond, f"beyond the joint limits (joint, limit, ratio): {beyond}"


# How far a plant's position stop gives under load (ratio to the range; measured 2026-12-25 on
# HOAP-2's stairs, the ankle pitch at its stop): pybullet's hard stop 1.0014, MuJoCo's soft limit
# constraint (its default solref, a 0.02 s time constant) 1.011.
STOP_GIVE = {"pybullet": 1.002, "mujoco": 1.015}


def plan_exceeds(fit):
    """The limit kinds the fitted plan itself goes beyond (`dcmwalk plan --json`'s `fit`):
    {kind: joint} from its `beyond` (a gait, warned at load) and its peaks (a preset's positions
    are reported, not refused: docs/limits.md "At plan time")."""
    out = {}
    if fit.get("beyond"):
        out[fit["beyond"]["limit"]] = fit["beyond"]["joint"]
    for kind, key in (("position", "position"), ("velocity", "speed")):
        if fit[key]["ratio"] > 1.0:
            out.setdefault(kind, fit[key]["joint"])
    return out


def beyond_the_plans_limits(summary, fit, engine="pybullet"):
    """The (joint, limit, ratio) of `summary` beyond what its plan allows (docs/limits.md "CI
    walks"; `fit`: the plan's `fit`, scenarios.WalkPlan.fit): every ratio > 1 when the plan fits every limit; when it does not (the walk then
    parts from it), any position no further than the plant's stop (STOP_GIVE), a speed beyond
    its limit only where the plan needs one, no torque beyond its limit, and each limit the
    plan names reached (>= 0.95) at its joint. [] = none."""
    ratios = summary.get("joint_limit_ratios")
    if not ratios:
        raise ValueError("summary has no joint_limit_ratios")
    exceeds = plan_exceeds(fit)
    out = []
    for j, r in ratios.items():
        for k, x in r.items():
            if x <= 1.0:
                continue
            if k == "position":
                allowed = bool(exceeds) and x <= STOP_GIVE[engine]
            else:
                allowed = k in exceeds
            if not allowed:
                out.append((j, k, x))
    for k, j in exceeds.items():
        if ratios[j][k] < 0.95:
            out.append((j, k, ratios[j][k], "the plan's limit not reached"))
    return out


def assert_within_the_plans_limits(summary, fit, engine="pybullet"):
    """Asserts `beyond_the_plans_limits` is empty, naming what is beyond."""
    beyond = beyond_the_plans_limits(summary, fit, engine)
    assert not beyond, f"beyond the joint limits its plan allows (joint, limit, ratio): {beyond}; plan: {fit}"
