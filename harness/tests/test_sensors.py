"""Sensor models of the plant (dcmwalk_harness.sensors): noise statistics from seeded samples,
quantization, the driver's velocity, attitude drift, the delay line, seeds, config errors."""
import math
import subprocess
import sys

import numpy as np
import pytest

from dcmwalk_harness import sensors as S
from dcmwalk_harness.angles import yaw_rad

DT = 1e-3


def cfg(**over):
    return S.load_config(overrides=over)


def rest_truth(n=20, q=None, quat=(0.0, 0.0, 0.0, 1.0)):
    return {"q": np.zeros(n) if q is None else q, "qd": np.zeros(n), "gyro": np.zeros(3),
            "acc": np.array([0.0, 0.0, 9.81]), "quat": np.array(quat), "wrench_r": np.zeros(6),
            "wrench_l": np.zeros(6)}


def test_defaults_file_is_the_documented_realistic_one():
    c = S.load_config()
    s = c["sensors"]
    assert s["mode"] == "realistic" and s["noise_scale"] == 1.0 and s["latency_ticks"] == 0
    assert s["encoder"]["resolution_rad"] == pytest.approx(2 * math.pi / 65536)
    assert s["gyro"]["noise_density"] == pytest.approx(math.radians(0.014), rel=0.01)
    assert s["accelerometer"]["noise_density"] == pytest.approx(175e-6 * 9.81, rel=0.01)
    assert all(v == 1.0 for k, v in c["perturbation"].items() if k.endswith("scale"))


def test_white_noise_sigma_is_density_over_sqrt_dt():
    rng = np.random.default_rng(1)
    g = S.BiasedWhite(rng, 3, DT, 2.44e-4, 0.0, 0.0, 1.0)
    y = np.array([g(np.zeros(3)) for _ in range(20000)])
    sigma = 2.44e-4 / math.sqrt(DT)
    assert np.all(np.abs(y.std(axis=0) / sigma - 1.0) < 0.03)  # 20000 samples: σ of σ̂ 0.5 %
    assert np.all(np.abs(y.mean(axis=0)) < 4 * sigma / math.sqrt(20000))


def test_constant_bias_is_drawn_once_with_its_sigma():
    b = np.array([S.BiasedWhite(np.random.default_rng(i), 3, DT, 0.0, 0.02, 0.0, 1.0).bias0 for i in range(1500)])
    assert abs(b.std() / 0.02 - 1.0) < 0.05  # 4500 draws: σ of σ̂ ≈ 1 %
    assert abs(b.mean()) < 4 * 0.02 / math.sqrt(b.size)
    # one sensor keeps its bias: the mean of its samples is b0 within the white noise's error
    g = S.BiasedWhite(np.random.default_rng(7), 3, DT, 1.72e-3, 0.02, 0.0, 1.0)
    y = np.array([g(np.zeros(3)) for _ in range(5000)])
    sigma = 1.72e-3 / math.sqrt(DT)
    assert np.all(np.abs(y.mean(axis=0) - g.bias0) < 4 * sigma / math.sqrt(5000))
    assert np.all(np.abs(g.bias0) > 0)


def test_bias_random_walk_variance_grows_linearly():
    n, runs, rw = 400, 600, 2.66e-5
    ends = []
    for i in range(runs):
        g = S.BiasedWhite(np.random.default_rng([3, i]), 3, DT, 0.0, 0.0, rw, 1.0)
        for _ in range(n):
            y = g(np.zeros(3))
        assert np.array_equal(y, g.walk)  # no white noise, no constant bias: the output is the walk
        ends.append(g.walk)
    ends = np.array(ends)
    want = rw * math.sqrt(n * DT)  # σ of the walk after n steps
    assert abs(ends.std() / want - 1.0) < 0.06  # 1800 samples: σ of σ̂ ≈ 1.7 %


def test_encoder_quantization_step_and_noise():
    res = 2 * math.pi / 65536
    q = np.random.default_rng(0).uniform(-2, 2, 5000)
    e = S.Encoder(np.random.default_rng(1), q.size, res, 0.0, 1.0)
    y = e(q)
    counts = y / res
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    assert np.max(np.abs(y - q)) <= res / 2 + 1e-15
    assert abs((y - q).std() / (res / math.sqrt(12)) - 1.0) < 0.05  # uniform rounding error
    en = S.Encoder(np.random.default_rng(2), q.size, res, 2e-4, 1.0)
    err = en(q) - q
    assert abs(err.std() / math.sqrt(2e-4 ** 2 + res ** 2 / 12) - 1.0) < 0.05


def test_velocity_is_the_filtered_difference_of_the_encoder():
    res = 2 * math.pi / 65536
    v_true = 0.37
    raw = S.JointVelocity(None, 1, DT, "difference", 0.0, 0.0, 1.0)
    filt = S.JointVelocity(None, 1, DT, "difference", 100.0, 0.0, 1.0)
    enc = S.Encoder(None, 1, res, 0.0, 1.0)
    yr, yf = [], []
    for k in range(2000):
        qm = enc(np.array([v_true * k * DT]))
        yr.append(raw(qm, None)[0])
        yf.append(filt(qm, None)[0])
    yr, yf = np.array(yr), np.array(yf)
    assert yr[0] == 0.0
    steps = yr[1:] / (res / DT)  # unfiltered: a whole number of counts per tick
    assert np.allclose(steps, np.round(steps), atol=1e-6)
    assert abs(yr[1:].mean() - v_true) < res / DT / 2000 * 2  # the counts sum to the distance
    assert abs(yf[500:].mean() - v_true) / v_true < 0.01
    assert yf[500:].std() < 0.5 * yr[500:].std()  # the low-pass cuts the quantization noise
    noisy = S.JointVelocity(np.random.default_rng(4), 3, DT, "noisy", 0.0, 0.01, 1.0)
    z = np.array([noisy(None, np.ones(3)) for _ in range(5000)])
    assert abs(z.std() / 0.01 - 1.0) < 0.04 and abs(z.mean() - 1.0) < 4 * 0.01 / math.sqrt(z.size)


def test_attitude_yaw_drift_and_angle_noise():
    drift = 1.45e-4
    a = S.Attitude(None, DT, True, drift, 0.0, 1.0)
    for _ in range(10001):
        q = a(np.array([0.0, 0.0, 0.0, 1.0]))
    yaw = yaw_rad(q)
    assert yaw == pytest.approx(drift * 10.0, rel=1e-9)  # 10 s of drift
    n = S.Attitude(np.random.default_rng(5), DT, True, 0.0, 1.75e-3, 1.0)
    qs = np.array([n(np.array([0.0, 0.0, 0.0, 1.0])) for _ in range(5000)])
    roll = 2 * qs[:, 0]  # small angles
    assert abs(roll.std() / 1.75e-3 - 1.0) < 0.05
    assert np.allclose(np.linalg.norm(qs, axis=1), 1.0)
    off = S.Attitude(None, DT, False, drift, 0.0, 1.0)
    assert np.all(np.isnan(off(np.array([0.0, 0.0, 0.0, 1.0]))))


def test_force_torque_offset_and_noise():
    offs = np.array([S.ForceTorque(np.random.default_rng(i), 0.2, 0.005, 0.3, 0.005, 1.0).offset
                     for i in range(1000)])
    assert abs(offs[:, :3].std() / 0.3 - 1.0) < 0.06 and abs(offs[:, 3:].std() / 0.005 - 1.0) < 0.06
    ft = S.ForceTorque(np.random.default_rng(9), 0.2, 0.005, 0.3, 0.005, 1.0)
    w = np.array([0.0, 0.0, 40.0, 0.1, -0.2, 0.0])
    y = np.array([ft(w) for _ in range(5000)]) - w
    assert np.all(np.abs(y.mean(axis=0) - ft.offset) < 4 * np.array([0.2] * 3 + [0.005] * 3) / math.sqrt(5000))
    assert np.all(np.abs(y.std(axis=0) / np.array([0.2] * 3 + [0.005] * 3) - 1.0) < 0.05)


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_latency_delays_every_field_by_exactly_n_ticks(n):
    res = 2 * math.pi / 65536
    m = S.SensorModel(cfg(**{"sensors.latency_ticks": n, "sensors.noise_scale": 0.0,
                             "sensors.joint_velocity.mode": "ideal"}), 0, 20, DT)
    outs = []
    for k in range(10):
        t = rest_truth(q=np.full(20, k * 7 * res), quat=(0.0, 0.0, math.sin(0.01 * k), math.cos(0.01 * k)))
        t["qd"] = np.full(20, float(k))
        t["gyro"] = np.array([k, 0.0, 0.0])
        t["wrench_r"] = np.full(6, float(k))
        outs.append(m.measure(t))
    for k in range(10):
        src = max(0, k - n)  # the first sample fills the line
        o = outs[k]
        assert o["q"][0] == pytest.approx(src * 7 * res, abs=1e-12)
        assert o["qd"][0] == src and o["gyro"][0] == src and o["wrench_r"][0] == src
        assert o["quat"][2] == pytest.approx(math.sin(0.01 * src))


def test_ideal_mode_returns_the_truth_exactly():
    m = S.SensorModel(cfg(**{"sensors.mode": "ideal"}), 0, 20, DT)
    rng = np.random.default_rng(0)
    for _ in range(3):
        t = {"q": rng.normal(size=20), "qd": rng.normal(size=20), "gyro": rng.normal(size=3),
             "acc": rng.normal(size=3), "quat": np.array([0.0, 0.6, 0.0, 0.8]),
             "wrench_r": rng.normal(size=6), "wrench_l": rng.normal(size=6)}
        o = m.measure(t)
        for k in t:
            assert np.array_equal(o[k], t[k]), k


def test_seeds_reproducible_and_distinct():
    def run(seed):
        m = S.SensorModel(S.load_config(), seed, 20, DT)
        return [m.measure(rest_truth()) for _ in range(50)]

    a, b, c = run(3), run(3), run(4)
    for x, y in zip(a, b):
        for k in S.FIELDS:
            assert np.array_equal(x[k], y[k], equal_nan=True), k
    assert not np.array_equal(a[-1]["gyro"], c[-1]["gyro"])
    assert not np.array_equal(a[-1]["wrench_l"], c[-1]["wrench_l"])


def test_noise_scale_multiplies_every_sigma():
    def gyro_std(k):
        m = S.SensorModel(cfg(**{"sensors.noise_scale": k}), 1, 20, DT)
        return np.array([m.measure(rest_truth())["gyro"] for _ in range(4000)]).std()

    assert gyro_std(0.0) == 0.0
    assert gyro_std(3.0) / gyro_std(1.0) == pytest.approx(3.0, rel=0.08)


@pytest.mark.parametrize("over,field", [
    ({"sensors.gyro.noise_densty": 1.0}, "sensors.gyro.noise_densty"),
    ({"sensors.latency_ticks": 4}, "sensors.latency_ticks"),
    ({"sensors.latency_ticks": 1.5}, "sensors.latency_ticks"),
    ({"sensors.force_torque.force_noise_std": -0.1}, "sensors.force_torque.force_noise_std"),
    ({"sensors.mode": "perfect"}, "sensors.mode"),
    ({"sensors.joint_velocity.mode": "kalman"}, "sensors.joint_velocity.mode"),
    ({"sensors.attitude.enabled": 1}, "sensors.attitude.enabled"),
    ({"perturbation.mass_scale": 0.0}, "perturbation.mass_scale"),
    ({"perturbation.bogus": 1.0}, "perturbation.bogus"),
])
def test_bad_field_is_a_clear_error_naming_it(over, field):
    with pytest.raises(S.ConfigError, match=field.replace(".", r"\.")):
        S.load_config(overrides=over)


def test_bad_config_file_fails_the_plant_with_the_field(tmp_path):
    bad = tmp_path / "plant.toml"
    bad.write_text("[sensors.gyro]\nbias_sdt = 0.1\n")
    with pytest.raises(S.ConfigError, match=r"sensors\.gyro\.bias_sdt"):
        S.load_config(bad)
    r = subprocess.run([sys.executable, "-m", "dcmwalk_harness.plant", "--plant-config", str(bad),
                        "--handshake-timeout", "0.1"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "sensors.gyro.bias_sdt" in r.stderr


def test_config_file_overrides_only_its_fields(tmp_path):
    f = tmp_path / "plant.toml"
    f.write_text("[sensors]\nlatency_ticks = 2\n[sensors.gyro]\nbias_std = 0\n")
    c = S.load_config(f)
    assert S.load_config()["sensors"]["latency_ticks"] != 2
    assert c["sensors"]["latency_ticks"] == 2 and c["sensors"]["gyro"]["bias_std"] == 0.0
    assert c["sensors"]["gyro"]["noise_density"] == S.load_config()["sensors"]["gyro"]["noise_density"]
