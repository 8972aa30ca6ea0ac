//! Two processes over real shared memory: the pybullet plant (Python) and `dcmwalk-hold`.
//! Standing 10 simulated seconds in lockstep (robot stands, every seq answered exactly once),
//! and killing either process: the survivor reports it and exits non-zero in bounded time;
//! SIGTERM to either process: it tells the other, which stops cleanly (exit 0).
//! Needs the project's Python venv (pybullet, iceoryx2, ruckig: `harness/requirements.txt`):
//! each test is `#[ignore = "venv: …"]` (tests/integration/venv/mod.rs: `harness/check` runs them; by hand
//! `cargo test --test integration ipc_stand:: -- --ignored`) and fails, saying why, without the venv.
use crate::venv;
use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A child process killed (SIGKILL) and reaped on drop, whatever the test outcome.
struct Proc {
    name: &'static str,
    child: Option<Child>,
    stdout: Option<std::thread::JoinHandle<String>>,
    stderr_lines: mpsc::Receiver<String>,
    stderr: Vec<String>,
}

impl Proc {
    fn spawn(name: &'static str, mut cmd: Command) -> Proc {
        let mut child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        let mut out = child.stdout.take().expect("stdout");
        let err = child.stderr.take().expect("stderr");
        let stdout = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = out.read_to_string(&mut s);
            s
        });
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Proc {
            name,
            child: Some(child),
            stdout: Some(stdout),
            stderr_lines: rx,
            stderr: Vec::new(),
        }
    }

    /// Waits until a stderr line contains `needle` (or the timeout passes).
    fn wait_stderr(&mut self, needle: &str, timeout: Duration) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            match self.stderr_lines.recv_timeout(Duration::from_millis(100)) {
                Ok(line) => {
                    let hit = line.contains(needle);
                    self.stderr.push(line);
                    if hit {
                        return true;
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return false,
            }
        }
        false
    }

    /// Waits for the exit (SIGKILL at the timeout); returns (code, stdout, stderr, elapsed).
    fn finish(&mut self, timeout: Duration) -> (Option<i32>, String, String, Duration) {
        let t0 = Instant::now();
        let mut child = self.child.take().expect("child");
        let status = loop {
            if let Some(st) = child.try_wait().expect("try_wait") {
                break Some(st);
            }
            if t0.elapsed() > timeout {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let elapsed = t0.elapsed();
        let out = self
            .stdout
            .take()
            .map(|h| h.join().unwrap_or_default())
            .unwrap_or_default();
        while let Ok(l) = self.stderr_lines.recv_timeout(Duration::from_millis(200)) {
            self.stderr.push(l);
        }
        let code = status.and_then(|s| s.code());
        (code, out, self.stderr.join("\n"), elapsed)
    }

    /// Pid of this child (a process this test started).
    fn pid(&self) -> libc::pid_t {
        let c = self.child.as_ref().expect("child still running");
        c.id() as libc::pid_t
    }

    /// SIGTERM to this child (a process this test started).
    fn terminate(&mut self) {
        if let Some(c) = self.child.as_ref() {
            // SAFETY: plain kill(2) on the pid of our own child.
            unsafe {
                libc::kill(c.id() as libc::pid_t, libc::SIGTERM);
            }
        }
    }

    fn kill(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            eprintln!("cleanup: killing {}", self.name);
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn plant(py: &PathBuf, instance: &str, duration: f64, peer_timeout: f64) -> Proc {
    let mut cmd = Command::new(py);
    cmd.current_dir(root())
        .env("PYTHONPATH", root().join("harness"))
        // the robot's facts (`dcmwalk robot --json`): this test build's dcmwalk, no other build
        .env("DCMWALK_TOOL", env!("CARGO_BIN_EXE_dcmwalk"))
        .args(["-m", "dcmwalk_harness.plant", "--instance", instance])
        .args(["--duration", &duration.to_string()])
        .args(["--peer-timeout", &peer_timeout.to_string()])
        .args(["--handshake-timeout", "60"]);
    Proc::spawn("plant", cmd)
}

fn hold(instance: &str, peer_timeout: f64) -> Proc {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_dcmwalk-hold"));
    cmd.current_dir(root())
        .args(["--instance", instance])
        .args(["--peer-timeout", &peer_timeout.to_string()])
        .args(["--handshake-timeout", "120"]);
    Proc::spawn("dcmwalk-hold", cmd)
}

fn summary(stdout: &str) -> serde_json::Value {
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("SUMMARY "))
        .unwrap_or_else(|| panic!("no SUMMARY line in:\n{stdout}"));
    serde_json::from_str(line).unwrap_or_else(|e| panic!("bad summary {line}: {e}"))
}

fn instance(tag: &str) -> String {
    format!("test-{tag}-{}", std::process::id())
}

/// Plant (60 s) + hold client on a fresh instance, both with `peer_timeout`, past the handshake
/// and 0.5 s into the run.
fn running_pair(tag: &str, peer_timeout: f64) -> (Proc, Proc) {
    let py = venv::python();
    let inst = instance(tag);
    let mut p = plant(&py, &inst, 60.0, peer_timeout);
    let h = hold(&inst, peer_timeout);
    assert!(
        p.wait_stderr("handshake done", Duration::from_secs(120)),
        "no handshake: {:?}",
        p.stderr
    );
    std::thread::sleep(Duration::from_millis(500));
    (p, h)
}

#[test]
#[ignore = "venv: starts the pybullet plant (Python, tests/integration/venv/mod.rs)"]
fn ipc_stand_10s_lockstep() {
    let py = venv::python();
    let inst = instance("stand");
    let mut p = plant(&py, &inst, 10.0, 10.0);
    let mut h = hold(&inst, 10.0);
    let (pc, pout, perr, _) = p.finish(Duration::from_secs(600));
    let (hc, hout, herr, _) = h.finish(Duration::from_secs(30));
    assert_eq!(pc, Some(0), "plant failed:\n{perr}\n{pout}");
    assert_eq!(hc, Some(0), "dcmwalk-hold failed:\n{herr}\n{hout}");
    let ps = summary(&pout);
    let hs = summary(&hout);
    eprintln!("plant {ps}\nhold {hs}");
    // every seq answered exactly once, in order
    assert_eq!(ps["ticks"], 10_000);
    assert_eq!(ps["answered"], 10_000);
    for k in ["duplicates", "late", "unexpected", "misses"] {
        assert_eq!(ps[k], 0, "{k}");
    }
    assert_eq!(hs["ticks"], 10_000);
    assert_eq!(hs["first_seq"], 1);
    assert_eq!(hs["last_seq"], 10_000);
    assert_eq!(hs["gaps"], 0);
    assert_eq!(hs["repeats"], 0);
    // it stands: base height within 15 mm of the hand-over, tilt below 3°
    let z0 = ps["base_z_handover"].as_f64().expect("z0");
    let zmin = ps["min_base_z"].as_f64().expect("zmin");
    assert!((z0 - 0.2102).abs() < 3e-3, "hand-over base height {z0}");
    assert!(zmin > z0 - 0.015, "base sank to {zmin} (hand-over {z0})");
    let tilt = ps["max_tilt_deg"].as_f64().expect("tilt");
    assert!(tilt < 3.0, "tilt {tilt}°");
}

#[test]
#[ignore = "venv: starts the pybullet plant (Python, tests/integration/venv/mod.rs)"]
fn ipc_kill_plant_controller_reports() {
    let (mut p, mut h) = running_pair("killplant", 1.0);
    p.kill();
    let (hc, hout, herr, elapsed) = h.finish(Duration::from_secs(30));
    assert_eq!(hc, Some(3), "dcmwalk-hold should exit 3:\n{herr}\n{hout}");
    assert!(herr.contains("plant dead or stalled"), "{herr}");
    assert!(elapsed < Duration::from_secs(30), "bounded exit");
    let hs = summary(&hout);
    assert!(hs["ticks"].as_u64().expect("ticks") > 0);
}

#[test]
#[ignore = "venv: starts the pybullet plant (Python, tests/integration/venv/mod.rs)"]
fn ipc_kill_controller_plant_reports() {
    let (mut p, mut h) = running_pair("killctrl", 1.0);
    h.kill();
    let (pc, pout, perr, elapsed) = p.finish(Duration::from_secs(30));
    assert_eq!(pc, Some(3), "plant should exit 3:\n{perr}\n{pout}");
    assert!(perr.contains("dead or stalled"), "{perr}");
    assert!(elapsed < Duration::from_secs(30), "bounded exit");
    let ps = summary(&pout);
    assert!(ps["ticks"].as_u64().expect("ticks") > 0);
    assert_eq!(ps["duplicates"], 0);
}

#[test]
#[ignore = "venv: starts the pybullet plant (Python, tests/integration/venv/mod.rs)"]
fn ipc_sigterm_controller_clean_shutdown() {
    let (mut p, mut h) = running_pair("termctrl", 5.0);
    h.terminate();
    let (hc, hout, herr, _) = h.finish(Duration::from_secs(30));
    let (pc, pout, perr, _) = p.finish(Duration::from_secs(30));
    assert_eq!(hc, Some(130), "dcmwalk-hold on SIGTERM:\n{herr}\n{hout}");
    assert_eq!(
        pc,
        Some(0),
        "plant after the controller's shutdown:\n{perr}\n{pout}"
    );
    let ps = summary(&pout);
    assert_eq!(ps["controller_shutdown"], true);
    assert_eq!(ps["duplicates"], 0);
}

#[test]
#[ignore = "venv: starts the pybullet plant (Python, tests/integration/venv/mod.rs)"]
fn ipc_sigterm_plant_clean_shutdown() {
    let (mut p, mut h) = running_pair("termplant", 5.0);
    p.terminate();
    let (pc, pout, perr, _) = p.finish(Duration::from_secs(30));
    let (hc, hout, herr, _) = h.finish(Duration::from_secs(30));
    assert_eq!(pc, Some(130), "plant on SIGTERM:\n{perr}\n{pout}");
    assert_eq!(
        hc,
        Some(0),
        "dcmwalk-hold after the plant's shutdown:\n{herr}\n{hout}"
    );
    let hs = summary(&hout);
    assert_eq!(hs["gaps"], 0);
    assert_eq!(hs["repeats"], 0);
}

/// SIGSTOP/SIGCONT (50 ms) of the hold client, then of the plant, twice: the interrupted waits
/// are retried on both sides and the pair runs on (no seq gap, no repeat, the plant never
/// holds); the stalls are counted by the client (`gap_max_us` ≥ 40 ms). Then SIGTERM ends it.
#[test]
#[ignore = "venv: starts the pybullet plant (Python, tests/integration/venv/mod.rs)"]
fn ipc_stop_continue_of_either_side_keeps_the_pair_running() {
    let (mut p, mut h) = running_pair("stopcont", 5.0);
    for _ in 0..2 {
        for pid in [h.pid(), p.pid()] {
            // SAFETY: plain kill(2) on the pid of our own child.
            unsafe { libc::kill(pid, libc::SIGSTOP) };
            std::thread::sleep(Duration::from_millis(50));
            // SAFETY: as above.
            unsafe { libc::kill(pid, libc::SIGCONT) };
            std::thread::sleep(Duration::from_millis(200));
        }
    }
    p.terminate();
    let (pc, pout, perr, _) = p.finish(Duration::from_secs(30));
    let (hc, hout, herr, _) = h.finish(Duration::from_secs(30));
    assert_eq!(pc, Some(130), "plant on SIGTERM:\n{perr}\n{pout}");
    assert_eq!(hc, Some(0), "dcmwalk-hold:\n{herr}\n{hout}");
    let ps = summary(&pout);
    let hs = summary(&hout);
    assert_eq!(ps["holds"], 0, "{ps}");
    assert_eq!(ps["ticks"], ps["answered"], "{ps}");
    assert_eq!(hs["gaps"], 0);
    assert_eq!(hs["repeats"], 0);
    assert!(
        hs["gap_max_us"].as_f64().expect("gap_max_us") >= 40_000.0,
        "{hs}"
    );
}
