//! IPC latency benchmark (run by harness/bench): round trip SensorBlock → CommandBlock with the
//! same seq, Rust↔Rust and Python↔Rust, busy-poll (`spin`) and `listener` waiting, printing
//! p50 / p99 / p99.9 / p99.99 / max; then the lockstep rate of the pybullet plant (ticks/s).
//! The pinger plays the plant (publishes the sensor block), the echo plays the controller.
//! Subcommands `echo` (the Rust controller side) is started by this binary itself.
use clap::{Parser, Subcommand};
use core::time::Duration;
use dcmwalk_ipc::lockstep::{open_node, Inbox, Outbox};
use dcmwalk_ipc::*;
use std::io::Read;
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "dcmwalk IPC round-trip latency and lockstep rate")]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    /// Round trips measured per configuration (after the warm-up).
    #[arg(long, default_value_t = 100_000)]
    samples: usize,
    /// Warm-up round trips (not measured).
    #[arg(long, default_value_t = 1_000)]
    warmup: usize,
    /// Wait modes to measure (comma separated: spin, listener, hybrid).
    #[arg(long, default_value = "spin,listener")]
    modes: String,
    /// Pingers to measure (comma separated: rust, python).
    #[arg(long, default_value = "rust,python")]
    peers: String,
    /// Simulated seconds of the lockstep-rate run per mode (0 = skip).
    #[arg(long, default_value_t = 5.0)]
    lockstep_seconds: f64,
    /// Python with pybullet and iceoryx2 (default: $DCMWALK_PYTHON or python3).
    #[arg(long)]
    python: Option<String>,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Controller side: answer every sensor sample with a command of the same seq.
    Echo {
        #[arg(long)]
        instance: String,
        #[arg(long, default_value = "listener")]
        wait: String,
        /// Answer MODE_HOLD about the first tick's joints (kp 30 legs / 5 arms, kd 0.05)
        /// so the plant keeps standing; otherwise zero damping.
        #[arg(long)]
        hold: bool,
        /// Seconds without a sample before giving up (exit 3).
        #[arg(long, default_value_t = 20.0)]
        peer_timeout: f64,
    },
}

const SPIN_BUDGET: Duration = Duration::from_micros(50);

fn mode(s: &str) -> Result<WaitMode, String> {
    WaitMode::parse(s).ok_or_else(|| format!("unknown wait mode {s:?}"))
}

fn echo(instance: &str, wait: &str, hold: bool, peer_timeout: f64) -> Result<(), String> {
    let cfg = LockstepConfig {
        instance: instance.to_string(),
        node_name: "dcmwalk-bench-echo".to_string(),
        wait: mode(wait)?,
        spin_budget: SPIN_BUDGET,
    };
    let port = ControllerPort::open(&cfg).map_err(|e| e.to_string())?;
    let mut s = SensorBlock::default();
    let mut cmd = CommandBlock::default();
    let mut have_ref = false;
    let timeout = Duration::from_secs_f64(peer_timeout);
    loop {
        port.wait_sensor(&mut s, timeout)
            .map_err(|e| format!("echo: {e}"))?;
        if s.flags & SENSOR_FLAG_SHUTDOWN != 0 {
            return Ok(());
        }
        if s.flags & SENSOR_FLAG_HELLO != 0 {
            port.answer_hello().map_err(|e| e.to_string())?;
            continue;
        }
        if hold && !have_ref {
            cmd.mode = MODE_HOLD;
            cmd.q_ref = s.q;
            cmd.n_joints = s.n_joints;
            for j in 0..(s.n_joints as usize).min(NJ_MAX) {
                cmd.kp.v[j] = if j < 12 { 30.0 } else { 5.0 };
                cmd.kd.v[j] = 0.05;
            }
            have_ref = true;
        }
        cmd.seq = s.seq;
        port.send_command(&cmd).map_err(|e| e.to_string())?;
    }
}

fn spawn_echo(instance: &str, wait: &str, hold: bool) -> Result<Child, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut c = Command::new(exe);
    c.args(["echo", "--instance", instance, "--wait", wait]);
    if hold {
        c.arg("--hold");
    }
    c.stdin(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start the echo: {e}"))
}

/// Rust pinger: `warmup + n` round trips; returns the measured ones (ns).
fn rust_ping(instance: &str, wait: WaitMode, n: usize, warmup: usize) -> Result<Vec<u64>, String> {
    let names = ServiceNames::new(instance);
    let node = open_node("dcmwalk-bench-ping").map_err(|e| e.to_string())?;
    let out: Outbox<SensorBlock> =
        Outbox::open(&node, &names.sensor, &names.sensor_event).map_err(|e| e.to_string())?;
    let inbox: Inbox<CommandBlock> =
        Inbox::open(&node, &names.command, &names.command_event).map_err(|e| e.to_string())?;
    let mut s = SensorBlock {
        flags: SENSOR_FLAG_HELLO,
        ..SensorBlock::default()
    };
    let mut c = CommandBlock::default();
    let t_hs = Instant::now();
    loop {
        out.send(&s, wait.notifies()).map_err(|e| e.to_string())?;
        let ok = inbox.wait_one(
            &node,
            &mut c,
            WaitMode::Listener,
            SPIN_BUDGET,
            Duration::from_millis(20),
        );
        if ok.is_ok() && c.flags & CMD_FLAG_HELLO != 0 {
            break;
        }
        if t_hs.elapsed() > Duration::from_secs(30) {
            return Err("echo did not answer the handshake".into());
        }
    }
    // drain extra hello answers
    std::thread::sleep(Duration::from_millis(50));
    while inbox.take_one(&mut c).unwrap_or(false) {}
    s.flags = 0;
    let mut rts = Vec::with_capacity(n);
    let timeout = Duration::from_secs(5);
    for i in 0..(warmup + n) as u64 {
        s.seq = i + 1;
        let t0 = Instant::now();
        out.send(&s, wait.notifies()).map_err(|e| e.to_string())?;
        loop {
            inbox
                .wait_one(&node, &mut c, wait, SPIN_BUDGET, timeout)
                .map_err(|e| format!("ping seq {}: {e}", s.seq))?;
            if c.seq == s.seq {
                break;
            }
        }
        let rt = t0.elapsed().as_nanos() as u64;
        if i as usize >= warmup {
            rts.push(rt);
        }
    }
    s.flags = SENSOR_FLAG_SHUTDOWN;
    let _ = out.send(&s, wait.notifies());
    Ok(rts)
}

fn python_ping(
    py: &str,
    instance: &str,
    wait: &str,
    n: usize,
    warmup: usize,
) -> Result<Vec<u64>, String> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let mut child = Command::new(py)
        .current_dir(root)
        .env("PYTHONPATH", format!("{root}/harness"))
        .args(["-m", "dcmwalk_harness.ipc_bench", "--instance", instance])
        .args(["--wait", wait, "--samples", &n.to_string()])
        .args(["--warmup", &warmup.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {py}: {e}"))?;
    let mut text = String::new();
    if let Some(mut o) = child.stdout.take() {
        let _ = o.read_to_string(&mut text);
    }
    let st = child.wait().map_err(|e| e.to_string())?;
    if !st.success() {
        return Err(format!("python pinger failed: {st}"));
    }
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("RTT_NS "))
        .ok_or("python pinger printed no RTT_NS line")?;
    line.split_whitespace()
        .map(|w| w.parse::<u64>().map_err(|e| e.to_string()))
        .collect()
}

fn percentile(sorted: &[u64], p: f64) -> f64 {
    let i = ((p / 100.0) * (sorted.len() as f64 - 1.0)).round() as usize;
    sorted[i.min(sorted.len() - 1)] as f64 / 1e3
}

fn report(label: &str, mut rts: Vec<u64>) {
    if rts.is_empty() {
        println!("{label:<28} no samples");
        return;
    }
    rts.sort_unstable();
    println!(
        "{label:<28} n {:>7}  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  p99.99 {:>8.2}  max {:>9.2} µs",
        rts.len(),
        percentile(&rts, 50.0),
        percentile(&rts, 99.0),
        percentile(&rts, 99.9),
        percentile(&rts, 99.99),
        *rts.last().unwrap_or(&0) as f64 / 1e3
    );
}

fn lockstep_rate(py: &str, wait: &str, seconds: f64) -> Result<String, String> {
    let instance = format!("bench-lock-{}-{wait}", std::process::id());
    let mut echo = spawn_echo(&instance, wait, true)?;
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = Command::new(py)
        .current_dir(root)
        .env("PYTHONPATH", format!("{root}/harness"))
        .args(["-m", "dcmwalk_harness.plant", "--instance", &instance])
        .args(["--wait", wait, "--duration", &seconds.to_string()])
        .args(["--init", "direct", "--no-fall-stop"])
        .stdin(Stdio::null())
        .output();
    let _ = wait_or_kill(&mut echo, Duration::from_secs(10));
    let out = out.map_err(|e| format!("cannot start the plant: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("SUMMARY "))
        .ok_or("plant printed no SUMMARY")?;
    let field = |k: &str| -> String {
        line.split(&format!("\"{k}\": "))
            .nth(1)
            .and_then(|r| r.split([',', '}']).next())
            .unwrap_or("?")
            .to_string()
    };
    Ok(format!(
        "lockstep plant+echo {wait:<9} ticks {}  answered {}  {} ticks/s",
        field("ticks"),
        field("answered"),
        field("ticks_per_s")
    ))
}

fn wait_or_kill(child: &mut Child, timeout: Duration) -> Option<std::process::ExitStatus> {
    let t0 = Instant::now();
    loop {
        if let Ok(Some(st)) = child.try_wait() {
            return Some(st);
        }
        if t0.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn run(cli: &Cli) -> Result<(), String> {
    let py = cli
        .python
        .clone()
        .or_else(|| std::env::var("DCMWALK_PYTHON").ok())
        .unwrap_or_else(|| "python3".to_string());
    let modes: Vec<&str> = cli.modes.split(',').filter(|s| !s.is_empty()).collect();
    let peers: Vec<&str> = cli.peers.split(',').filter(|s| !s.is_empty()).collect();
    println!(
        "round trip SensorBlock ({} B) -> CommandBlock ({} B), same seq; {} samples + {} warm-up",
        core::mem::size_of::<SensorBlock>(),
        core::mem::size_of::<CommandBlock>(),
        cli.samples,
        cli.warmup
    );
    for peer in &peers {
        for m in &modes {
            let wait = mode(m)?;
            let instance = format!("bench-rt-{}-{peer}-{m}", std::process::id());
            let mut echo = spawn_echo(&instance, m, false)?;
            let res = match *peer {
                "rust" => rust_ping(&instance, wait, cli.samples, cli.warmup),
                "python" => python_ping(&py, &instance, m, cli.samples, cli.warmup),
                other => Err(format!("unknown peer {other:?}")),
            };
            if wait_or_kill(&mut echo, Duration::from_secs(10)).is_none() {
                eprintln!("echo did not stop; killed");
            }
            report(&format!("{peer}->rust {m}"), res?);
        }
    }
    if cli.lockstep_seconds > 0.0 {
        for m in &modes {
            println!("{}", lockstep_rate(&py, m, cli.lockstep_seconds)?);
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res = match &cli.cmd {
        Some(Cmd::Echo {
            instance,
            wait,
            hold,
            peer_timeout,
        }) => echo(instance, wait, *hold, *peer_timeout),
        None => run(&cli),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dcmwalk-ipc-bench: error: {e}");
            ExitCode::from(3)
        }
    }
}
