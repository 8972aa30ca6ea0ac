"""The walking tests' shared check of a walk's summary.json against the joint limits (issue 24,
docs/limits.md "CI walks"): every joint's largest ratio to each named limit (`joint_limit_ratios`,
from the plant's joint motion and the daemon's commanded torque) at most 1.0. Which limits a
walk asserts is the caller's: the position ratios of the default walks are left out where
docs/limits.md says why."""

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
