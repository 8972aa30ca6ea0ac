"""The daemon on the walk's step timing as given (`control.gains.fit_timing = false`).

The daemon's defaults fit the step timing to the joint speed limits at plan time (docs/limits.md
"At plan time"): HOAP-2's flat walk then takes 8.3 s instead of 5.05 s. The tests whose subject
is something else — a restart, a stall, an independent plant, the daemon's launch — run the walk
as given, so that their 6–7 s runs still hold the whole walk and their kill and stall moments stay
where they were chosen; the fit itself is tested by test_walk.py and tests/integration/plan_fit.rs."""


def given_timing_args(tmp_path):
    """`--config FILE` for dcmwalkd: the daemon's defaults with `fit_timing` off (the file in
    `tmp_path`)."""
    path = tmp_path / "given_timing.toml"
    path.write_text("[control.gains]\nfit_timing = false\n")
    return ["--config", str(path)]
