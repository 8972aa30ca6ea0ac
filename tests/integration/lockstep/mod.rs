//! The plant side of a lockstep run against `dcmwalkd` (the test-profile binary), for the tests
//! that drive it from a plant of their own (`mod lockstep;`: this directory, not a test target):
//! starting the daemon, the handshake, one sample and its answer per tick, the exit's SUMMARY.
#![allow(dead_code)]
use core::time::Duration;
use dcmwalk_ipc::lockstep::{open_node, Inbox, IpcNode, Outbox};
use dcmwalk_ipc::{
    CommandBlock, SensorBlock, ServiceNames, WaitMode, CMD_FLAG_HELLO, CMD_FLAG_SHUTDOWN,
    MODE_DAMPING, SENSOR_FLAG_HELLO,
};
use std::io::Read;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Instant;

/// The daemon's tick (s): sample `seq` is stamped `t_sim = (seq - 1) * DT`.
pub const DT: f64 = 1e-3;

/// Standard gravity of the accelerometer model (m/s², world −z).
pub const G: f64 = 9.81;

/// The sample of a model plant's state `st`: exact base fields, an ideal IMU at the base origin
/// (`a_w`: its acceleration over the last step; gyro and specific force in base axes), the
/// plant's contact wrenches (right, left) and contact flags.
pub fn model_plant_sample<const NJ: usize>(
    st: &dcmwalk::rbd::RobotState<NJ>,
    a_w: glam::DVec3,
    wrenches: &[[f64; 6]; 2],
    contacts: [bool; 2],
) -> SensorBlock {
    use dcmwalk_ipc::{JointVector, Quat, Vec3, Wrench};
    let q = st.quat_base_w;
    let inv = q.inverse();
    let xyzw = [q.x, q.y, q.z, q.w];
    SensorBlock {
        n_joints: NJ as u32,
        q: JointVector::from_head(&st.theta.into()),
        qd: JointVector::from_head(&st.theta_dot.into()),
        gt_r_base_w: Vec3 {
            v: st.r_base_w.to_array(),
        },
        gt_quat_base_w: Quat { xyzw },
        gt_v_base_w: Vec3 {
            v: st.v_base_w.to_array(),
        },
        gt_omega_base_w: Vec3 {
            v: st.omega_base_w.to_array(),
        },
        imu_quat_w: Quat { xyzw },
        imu_omega_imu: Vec3 {
            v: (inv * st.omega_base_w).to_array(),
        },
        imu_acc_imu: Vec3 {
            v: (inv * (a_w + glam::DVec3::new(0.0, 0.0, G))).to_array(),
        },
        wrench_r_sole_w: Wrench { fm: wrenches[0] },
        wrench_l_sole_w: Wrench { fm: wrenches[1] },
        contact_r: contacts[0] as u32,
        contact_l: contacts[1] as u32,
        ..SensorBlock::default()
    }
}

/// A running `dcmwalkd`, its stderr in a temporary file.
pub struct Daemon {
    child: Child,
    err_path: PathBuf,
}

impl Daemon {
    /// Starts `dcmwalkd` as instance `inst` with `args`, standing from the ground-truth state
    /// (the test plants have exact base fields) for `ticks` ticks, hybrid wait, no RT.
    pub fn start(inst: &str, ticks: u64, args: &[&str]) -> Self {
        let mut all = args.to_vec();
        all.extend(["--scenario", "stand", "--estimator", "ground_truth"]);
        Self::spawn(inst, ticks, &all)
    }

    /// Starts `dcmwalkd` as instance `inst` with `args` (the walk and the state source among
    /// them) for `ticks` ticks, hybrid wait, no RT.
    pub fn spawn(inst: &str, ticks: u64, args: &[&str]) -> Self {
        let err_path = std::env::temp_dir().join(format!("{inst}.err"));
        let child = Command::new(env!("CARGO_BIN_EXE_dcmwalkd"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(args)
            .args(["--instance", inst, "--no-rt", "--wait", "hybrid"])
            .args(["--max-ticks", &ticks.to_string()])
            .args(["--sample-timeout-ms", "5000"])
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&err_path).expect("stderr file"))
            .spawn()
            .expect("start dcmwalkd");
        Self { child, err_path }
    }

    /// What the daemon has written to stderr so far.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err_path).unwrap_or_default()
    }

    /// Waits for the exit, asserts it succeeded and returns its `SUMMARY` line's JSON.
    pub fn summary(mut self) -> serde_json::Value {
        let status = self.child.wait().expect("daemon exit");
        let mut out = String::new();
        self.child
            .stdout
            .take()
            .expect("stdout")
            .read_to_string(&mut out)
            .expect("read stdout");
        let err = self.stderr();
        let _ = std::fs::remove_file(&self.err_path);
        assert!(status.success(), "daemon exit {status:?}: {err}");
        let line = out
            .lines()
            .rev()
            .find_map(|l| l.strip_prefix("SUMMARY "))
            .unwrap_or_else(|| panic!("no SUMMARY: {out}\n{err}"));
        serde_json::from_str(line).expect("SUMMARY json")
    }
}

/// The plant's node and ports on a daemon instance, and the last command received.
pub struct Plant {
    node: IpcNode,
    sensor: Outbox<SensorBlock>,
    command: Inbox<CommandBlock>,
    /// The last command block received.
    pub c: CommandBlock,
}

impl Plant {
    /// Opens node `node_name` and the sensor and command ports of instance `inst`.
    pub fn open(inst: &str, node_name: &str) -> Self {
        let names = ServiceNames::new(inst);
        let node = open_node(node_name).expect("node");
        let sensor =
            Outbox::open(&node, &names.sensor, &names.sensor_event).expect("sensor outbox");
        let command =
            Inbox::open(&node, &names.command, &names.command_event).expect("command inbox");
        Self {
            node,
            sensor,
            command,
            c: CommandBlock::default(),
        }
    }

    /// The plant's iceoryx2 node (for the telemetry and steps services of a test).
    pub fn node(&self) -> &IpcNode {
        &self.node
    }

    /// Sends the hello built from `first` (its flags replaced by `SENSOR_FLAG_HELLO`) until the
    /// daemon answers it. Panics after 60 s, or when the daemon has exited, with its stderr.
    pub fn handshake(&mut self, first: &SensorBlock, daemon: &mut Daemon) {
        let hello = SensorBlock {
            flags: SENSOR_FLAG_HELLO,
            ..*first
        };
        let t0 = Instant::now();
        loop {
            self.sensor.send(&hello, true).expect("send hello");
            let got = self.command.wait_one(
                &self.node,
                &mut self.c,
                WaitMode::Hybrid,
                Duration::from_micros(50),
                Duration::from_millis(20),
            );
            if got.is_ok() && self.c.seq == 0 && self.c.flags & CMD_FLAG_HELLO != 0 {
                return;
            }
            let alive = daemon.child.try_wait().ok().flatten().is_none();
            assert!(
                t0.elapsed() < Duration::from_secs(60) && alive,
                "no handshake answer: {}",
                daemon.stderr()
            );
        }
    }

    /// Sends `sample` as tick `seq` (of `ticks`; seq and `t_sim` stamped) and returns the answer
    /// to it, in order, passing over re-answered hellos and the final safe command; `None` once
    /// the daemon shuts down. Panics when no answer comes within 10 s.
    pub fn tick(
        &mut self,
        seq: u64,
        ticks: u64,
        sample: &SensorBlock,
        daemon: &Daemon,
    ) -> Option<&CommandBlock> {
        let s = SensorBlock {
            seq,
            t_sim: (seq - 1) as f64 * DT,
            ..*sample
        };
        self.sensor.send(&s, true).expect("send sample");
        loop {
            let c = &mut self.c;
            self.command
                .wait_one(
                    &self.node,
                    c,
                    WaitMode::Hybrid,
                    Duration::from_micros(50),
                    Duration::from_secs(10),
                )
                .unwrap_or_else(|e| panic!("no answer to seq {seq}: {e}: {}", daemon.stderr()));
            if c.flags & CMD_FLAG_SHUTDOWN != 0 {
                return None;
            }
            if c.seq == 0 {
                continue; // a queued hello answered again
            }
            if c.seq == seq && c.mode == MODE_DAMPING && seq == ticks + 1 {
                continue; // the final safe command answers the pending sample
            }
            assert_eq!(c.seq, seq, "answers in order");
            return Some(&self.c);
        }
    }
}

/// Asserts what every clean run's SUMMARY says: exited at `ticks`, each answered with torques
/// (`answered` by the plant's count), no fault, no heap allocation in the loop and two slab
/// publishes per tick (command, telemetry) plus one per hello answered inside the loop.
pub fn assert_clean(s: &serde_json::Value, ticks: u64, answered: u64) {
    let n = |k: &str| s[k].as_u64().unwrap_or_else(|| panic!("SUMMARY.{k}: {s}"));
    assert_eq!(s["exit"], "max_ticks", "{s}");
    assert_eq!(n("ticks"), ticks);
    assert_eq!(answered, ticks, "every tick answered with torques");
    assert_eq!(n("first_fault_code"), 0, "{s}");
    assert_eq!(n("heap_in_loop"), 0, "heap allocations in the loop: {s}");
    let slab = n("slab_in_loop");
    assert!(
        (2 * ticks..2 * ticks + 64).contains(&slab),
        "slab allocations {slab} for {ticks} ticks"
    );
}
