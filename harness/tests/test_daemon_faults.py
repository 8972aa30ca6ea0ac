"""dcmwalkd against the scripted fake plant (two processes, real iceoryx2 shared memory, unique
instance names): every bad input and fault gives the safe command from the same tick
(MODE_DAMPING + the fault's status code, damping for safety.safe_damping_ms, then zero), a clear
rate-limited message naming the fault on the daemon's stderr, and no crash; SIGTERM/SIGINT end
with a final safe command, the telemetry flushed and exit 0; SIGUSR1 prints a snapshot without
disturbing the ticks; the telemetry service carries one TelemetryBlock per tick."""
import contextlib
import os
import signal
import sys

import pytest

from dcmwalk_harness.fake_plant import FAULTS, Child, daemon_binary

PY = sys.executable
SAFE_MS = 30
SAFE_KD = 0.04


def config(tmp_path, **loop):
    lp = {"sample_timeout_ms": 300, "connect_timeout_ms": 20000, **loop}
    # The scripted fake plant has exact base fields and no IMU model: the faults go into the
    # ground-truth fields, read with the ground-truth state source.
    text = 'scenario = "stand"\nestimator = "ground_truth"\n[safety]\n'
    text += f"safe_damping_ms = {SAFE_MS}\nsafe_damping = {SAFE_KD}\n[loop]\n"
    text += "".join(f"{k} = {v}\n" for k, v in lp.items())
    path = tmp_path / "daemon.toml"
    path.write_text(text)
    return str(path)


def start_daemon(tmp_path, instance, *extra, **loop):
    argv = [daemon_binary(), "--config", config(tmp_path, **loop), "--instance", instance, "--no-rt", *extra]
    return Child(argv, str(tmp_path), "daemon")


def start_fake(tmp_path, instance, fault, *extra):
    argv = [PY, "-m", "dcmwalk_harness.fake_plant", "--instance", instance, "--fault", fault,
            "--safe-damping", str(SAFE_KD), "--safe-damping-ms", str(SAFE_MS), *extra]
    return Child(argv, str(tmp_path), "fake_plant")


def instance(name):
    return f"tdf-{name}-{os.getpid()}"


@contextlib.contextmanager
def running(tmp_path, name, *daemon_extra):
    """The daemon and the fake plant (`run`, no good ticks to wait for) on a fresh instance,
    past "plant connected"; both closed afterwards."""
    inst = instance(name)
    d = start_daemon(tmp_path, inst, *daemon_extra)
    fp = start_fake(tmp_path, inst, "run", "--good-ticks", "0")
    try:
        assert d.wait_stderr("plant connected", 30), d.stderr()
        yield inst, d, fp
    finally:
        fp.close()
        d.close()


@pytest.fixture(scope="module", autouse=True)
def built():
    daemon_binary()


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fault_gives_safe_command_and_named_error(tmp_path, fault):
    code, text = FAULTS[fault]
    inst = instance(fault)
    d = start_daemon(tmp_path, inst)
    fp = None
    try:
        # value faults persist after the faulty tick (nan_q: the rate limit is exercised)
        extra = ["--persist"] if fault == "nan_q" else []
        fp = start_fake(tmp_path, inst, fault, "--after-ticks", str(SAFE_MS + 30), *extra)
        assert fp.wait(60) == 0, f"fake plant: {fp.stdout()}\n{fp.stderr()}\n--- daemon:\n{d.stderr()}"
        res = fp.json_line("RESULT")
        assert res["ok"], res
        rc = d.wait(30)
        err = d.stderr()
        summ = d.json_line("SUMMARY")
        assert summ is not None, err
        assert summ["first_fault_code"] == code, summ
        assert summ["heap_in_loop"] == 0
        if fault == "plant_missing":
            assert rc == 3, err
            assert summ["exit"] == "plant_missing"
            assert "plant missing" in err and f"fault code {code}" in err, err
        else:
            assert rc == 0, err
            assert summ["exit"] == "plant_shutdown"
            fseq = res["fault_seq"]
            assert summ["first_fault_seq"] == fseq
            assert any(f"error: seq {fseq}: " in ln and text in ln for ln in err.splitlines()), err
            assert summ["faulted_ticks"] == SAFE_MS + 31
            # one message, the repeats rate-limited and counted
            assert err.count(text) == 1, err
            if fault == "nan_q":
                assert f"{SAFE_MS + 30} more fault code 1 messages suppressed" in err, err
    finally:
        for c in (fp, d):
            if c is not None:
                c.close()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_final_safe_command_flush_exit_0(tmp_path, sig):
    csv = tmp_path / "tel.csv"
    with running(tmp_path, f"sig{int(sig)}", "--telemetry", str(csv)) as (_, d, fp):
        assert fp.wait_stderr("handshake done", 30), fp.stderr()
        import time

        time.sleep(0.4)
        d.signal(sig)
        assert d.wait(20) == 0, d.stderr()
        assert fp.wait(20) == 0, f"{fp.stdout()}\n{fp.stderr()}"
        res = fp.json_line("RESULT")
        assert res["ok"], res
        assert res["final_kd"] == pytest.approx(SAFE_KD)
        summ = d.json_line("SUMMARY")
        assert summ["exit"] == "signal"
        assert "terminated by signal" in d.stderr()
        # every tick in the file, flushed before exit (header + one row per tick)
        rows = csv.read_text().splitlines()
        assert len(rows) == summ["ticks"] + 1 == summ["telemetry_rows"] + 1
        assert summ["ticks"] >= 50
        # no heap in the loop; iceoryx2's one small allocation per send (ipc/tests/no_alloc.rs)
        # comes from the fixed slab: two sends per tick (command + telemetry) plus one per
        # hello answered inside the loop (the plant's repeated hellos, a handful)
        assert summ["heap_in_loop"] == 0
        assert 2 * summ["ticks"] <= summ["slab_in_loop"] <= 2 * summ["ticks"] + 20
        # the safe command answered one more sample than the nominal ticks
        assert res["answers"] == summ["ticks"] + 1
        if sig == signal.SIGTERM:  # the CSV reader on the recorded file
            png = tmp_path / "tel.png"
            r = Child([PY, "-m", "dcmwalk_harness.telemetry", "csv", str(csv), "--plot", str(png)],
                      str(tmp_path), "csv_reader")
            assert r.wait(60) == 0, r.stderr()
            import json

            figs = json.loads(r.stdout())
            assert figs["ticks"] == summ["ticks"] and figs["faulted_ticks"] == 0
            assert figs["dcm_err_max_mm"] < 5.0  # standing on a frozen state: the DCM stays put
            assert figs["compute_us_max"] > 0 and png.stat().st_size > 10_000


def test_sigusr1_snapshot_does_not_disturb_the_ticks(tmp_path):
    import time

    with running(tmp_path, "usr1") as (_, d, fp):
        time.sleep(0.3)
        d.signal(signal.SIGUSR1)
        time.sleep(0.3)
        d.signal(signal.SIGUSR1)
        time.sleep(0.3)
        d.signal(signal.SIGTERM)
        assert d.wait(20) == 0, d.stderr()
        assert fp.wait(20) == 0, fp.stderr()
        res = fp.json_line("RESULT")
        assert res["ok"], res  # every seq answered once, in order, with torques
        snaps = [ln for ln in d.stdout().splitlines() if ln.startswith("SNAPSHOT ")]
        assert len(snaps) == 2, d.stdout()
        import json

        a, b = (json.loads(s[9:]) for s in snaps)
        assert 0 < a["ticks"] < b["ticks"]
        # A snapshot reads `ticks` first, then walks the histograms: every tick counted before
        # has its record in (except the one in flight), later ones may be in too, never more
        # than the run's final tick count.
        summ = d.json_line("SUMMARY")
        assert a["compute"]["count"] <= b["ticks"]
        for h in ("compute", "wake"):
            assert b["ticks"] - 1 <= b[h]["count"] <= summ["ticks"], (h, b, summ["ticks"])
        for k in ("p50_us", "p99_us", "p999_us", "p9999_us", "max_us"):
            assert k in b["compute"] and k in b["wake"]
        assert "overruns" in b and b["status"] == 0
        assert d.stderr().count("SIGUSR1:") == 2


def test_live_telemetry_reader(tmp_path):
    with running(tmp_path, "live") as (inst, d, fp):
        reader = Child([PY, "-m", "dcmwalk_harness.telemetry", "live", "--instance", inst, "--every", "100",
                        "--count", "3", "--timeout", "20"], str(tmp_path), "reader")
        try:
            assert reader.wait(30) == 0, reader.stderr()
            lines = [ln for ln in reader.stdout().splitlines() if ln.startswith("seq")]
            assert len(lines) == 3, reader.stdout()
            seqs = [int(ln.split()[1]) for ln in lines]
            assert seqs == sorted(seqs) and len(set(s // 100 for s in seqs)) == 3
            assert all("status 0 mode 1" in ln for ln in lines)
            d.signal(signal.SIGTERM)
            assert d.wait(20) == 0
            assert fp.wait(20) == 0, fp.stderr()
            summ = d.json_line("SUMMARY")
            assert summ["ticks"] > seqs[-1]
        finally:
            reader.close()
