//! The pacing of the real-time loop, shared by `dcmwalkd` and `dcmwalk-hold`:
//! lockstep (wait, bounded, for each sample) or free-running (absolute-deadline periods, the
//! newest sample; or woken by each new sample), the typed exit reasons with their exit codes,
//! and the stall measure.
use super::rt;
use dcmwalk_ipc::{ControllerPort, LinkError, SensorBlock};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::Duration;

/// Exit code of a lost peer: plant missing after the handshake, or an iceoryx2 link failure
/// (the binaries' other codes are their own).
pub const EXIT_PEER: u8 = 3;

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// `loop.max_ticks` reached.
    MaxTicks,
    /// The plant sent its shutdown flag.
    PlantShutdown,
    /// SIGINT/SIGTERM.
    Signal,
    /// No sample within `loop.sample_timeout_ms`.
    PlantMissing,
    /// An iceoryx2 port failed.
    Link(LinkError),
}

impl Exit {
    /// The process exit code (`docs/daemon.md`).
    pub fn code(self) -> u8 {
        match self {
            Exit::MaxTicks | Exit::PlantShutdown | Exit::Signal => 0,
            Exit::PlantMissing | Exit::Link(_) => EXIT_PEER,
        }
    }

    /// The name in `SUMMARY.exit`.
    pub fn name(self) -> &'static str {
        match self {
            Exit::MaxTicks => "max_ticks",
            Exit::PlantShutdown => "plant_shutdown",
            Exit::Signal => "signal",
            Exit::PlantMissing => "plant_missing",
            Exit::Link(_) => "link_error",
        }
    }
}

/// What the pacer hands the loop.
pub enum Next {
    /// A sample is in `s`: received at `t_rx_ns`, after `wake_ns` (lockstep: the wait for it;
    /// free-running: wake-up minus deadline).
    Sample { t_rx_ns: u64, wake_ns: u64 },
    /// Free-running: no new sample this period.
    Idle,
    /// End of the loop.
    Exit(Exit),
}

/// How the loop is paced.
pub enum Pacer {
    /// Wait (bounded) for each sample and answer it.
    Lockstep { timeout: Duration },
    /// Free-running, woken by each new sample (bounded wait), the newest if several are
    /// pending: the plant keeps its own clock, the tick follows its state at once.
    OnSample { timeout: Duration },
    /// Tick every `period_ns` on absolute deadlines with the newest sample.
    Free {
        period_ns: u64,
        timeout_ns: u64,
        next_ns: u64,
        last_rx_ns: u64,
        started: bool,
    },
}

impl Pacer {
    /// Lockstep with a sample timeout.
    pub fn lockstep(timeout: Duration) -> Self {
        Pacer::Lockstep { timeout }
    }

    /// Free-running, woken by each sample, with a sample timeout.
    pub fn on_sample(timeout: Duration) -> Self {
        Pacer::OnSample { timeout }
    }

    /// Free-running at `period_us` with a sample timeout.
    pub fn free(period_us: u64, timeout: Duration) -> Self {
        Pacer::Free {
            period_ns: period_us * 1000,
            timeout_ns: timeout.as_nanos() as u64,
            next_ns: 0,
            last_rx_ns: 0,
            started: false,
        }
    }

    /// The next sample into `s`, or idle, or the end; `overruns` counts skipped free-running
    /// deadlines (single writer).
    pub fn next(
        &mut self,
        port: &ControllerPort,
        s: &mut SensorBlock,
        overruns: &AtomicU64,
    ) -> Next {
        match self {
            Pacer::Lockstep { timeout } => wait_for_sample(port, s, *timeout, false),
            Pacer::OnSample { timeout } => wait_for_sample(port, s, *timeout, true),
            Pacer::Free {
                period_ns,
                timeout_ns,
                next_ns,
                last_rx_ns,
                started,
            } => {
                let now = rt::now_ns();
                if !*started {
                    *started = true;
                    *next_ns = now + *period_ns;
                    *last_rx_ns = now;
                } else {
                    *next_ns += *period_ns;
                    if now > *next_ns {
                        // Overrun: skip the missed deadlines instead of bursting.
                        overruns.store(overruns.load(Relaxed).wrapping_add(1), Relaxed);
                        *next_ns = now + *period_ns - (now - *next_ns) % *period_ns;
                    }
                }
                rt::sleep_until_ns(*next_ns);
                let woke = rt::now_ns();
                if port.terminated() {
                    return Next::Exit(Exit::Signal);
                }
                match port.poll_latest_sensor(s) {
                    Ok(true) => {
                        *last_rx_ns = woke;
                        Next::Sample {
                            t_rx_ns: woke,
                            wake_ns: woke.saturating_sub(*next_ns),
                        }
                    }
                    Ok(false) if woke.saturating_sub(*last_rx_ns) > *timeout_ns => {
                        Next::Exit(Exit::PlantMissing)
                    }
                    Ok(false) => Next::Idle,
                    Err(e) => Next::Exit(Exit::Link(e)),
                }
            }
        }
    }
}

/// The next sample, waited for (bounded); with `newest`, any later pending ones supersede it.
fn wait_for_sample(
    port: &ControllerPort,
    s: &mut SensorBlock,
    timeout: Duration,
    newest: bool,
) -> Next {
    let t_wait = rt::now_ns();
    let got = port.wait_sensor(s, timeout).and_then(|()| {
        if newest {
            port.poll_latest_sensor(s).map(|_| ())
        } else {
            Ok(())
        }
    });
    match got {
        Ok(()) => {
            let t_rx_ns = rt::now_ns();
            Next::Sample {
                t_rx_ns,
                wake_ns: t_rx_ns.saturating_sub(t_wait),
            }
        }
        Err(LinkError::Timeout) => Next::Exit(Exit::PlantMissing),
        Err(LinkError::Terminated) => Next::Exit(Exit::Signal),
        Err(e) => Next::Exit(Exit::Link(e)),
    }
}

/// Periods missed by a gap of `gap_ns` between two samples: 0 up to one period, then one per
/// further (started) period.
pub fn missed_periods(gap_ns: u64, period_ns: u64) -> u64 {
    gap_ns.saturating_sub(1) / period_ns.max(1)
}
