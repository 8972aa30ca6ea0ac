//! Real-time set-up of the process, each step best effort: a step that is not permitted gives a
//! warning naming it and why, and the daemon goes on (a developer laptop has no RT rights).

/// What to ask of the OS.
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RtConfig {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page faults in the tick.
    pub lock_memory: bool,
    /// Bytes of stack touched once before the first tick.
    pub prefault_stack_bytes: usize,
    /// SCHED_FIFO priority 1..=99; 0 leaves the default scheduler.
    pub fifo_priority: i32,
    /// CPU to pin the tick thread to; `None` leaves the affinity alone.
    pub cpu: Option<usize>,
}

impl Default for RtConfig {
    fn default() -> Self {
        Self {
            lock_memory: true,
            prefault_stack_bytes: 256 * 1024,
            fifo_priority: 80,
            cpu: None,
        }
    }
}

/// A step of the real-time set-up that was not granted (the process goes on without it).
#[derive(Debug, thiserror::Error)]
pub enum RtWarning {
    #[error("rt: mlockall not permitted ({0}): page faults may hit the tick")]
    LockMemory(std::io::Error),
    #[error(
        "rt: SCHED_FIFO priority {priority} not permitted ({source}): running under the default scheduler"
    )]
    Fifo {
        priority: i32,
        source: std::io::Error,
    },
    #[error("rt: cpu {0} out of range: affinity unchanged")]
    CpuRange(usize),
    #[error("rt: pinning to cpu {cpu} failed ({source}): affinity unchanged")]
    Pin { cpu: usize, source: std::io::Error },
}

fn errno() -> std::io::Error {
    std::io::Error::last_os_error()
}

/// Applies `cfg` to the calling thread/process; returns one warning per step not granted.
pub fn setup(cfg: &RtConfig) -> Vec<RtWarning> {
    let mut warnings = Vec::new();
    if cfg.lock_memory {
        // SAFETY: plain syscall with constant flags.
        let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if r != 0 {
            warnings.push(RtWarning::LockMemory(errno()));
        }
    }
    prefault_stack(cfg.prefault_stack_bytes);
    if cfg.fifo_priority > 0 {
        let param = libc::sched_param {
            sched_priority: cfg.fifo_priority,
        };
        // SAFETY: `param` is a valid sched_param; pid 0 = this thread.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if r != 0 {
            warnings.push(RtWarning::Fifo {
                priority: cfg.fifo_priority,
                source: errno(),
            });
        }
    }
    if let Some(cpu) = cfg.cpu {
        // SAFETY: cpu_set_t is plain data; CPU_SET writes inside it (bounded by its size check below).
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            if cpu >= 8 * std::mem::size_of::<libc::cpu_set_t>() {
                warnings.push(RtWarning::CpuRange(cpu));
            } else {
                libc::CPU_SET(cpu, &mut set);
                if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                    warnings.push(RtWarning::Pin {
                        cpu,
                        source: errno(),
                    });
                }
            }
        }
    }
    warnings
}

/// Touches `bytes` of stack (one page per frame) so the tick's first calls take no page fault.
fn prefault_stack(bytes: usize) {
    prefault_pages(bytes.div_ceil(4096));
}

#[inline(never)]
fn prefault_pages(pages: usize) {
    let mut page = [0u8; 4096];
    std::hint::black_box(&mut page);
    if pages > 1 {
        prefault_pages(pages - 1);
    }
    // Used after the call, so the frame (and its page) stays alive: no tail call.
    std::hint::black_box(&page);
}

/// Monotonic clock in nanoseconds.
#[inline]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until the absolute monotonic time `deadline_ns` (`clock_nanosleep`, TIMER_ABSTIME),
/// so the period does not drift with the tick's own duration. Retries on EINTR.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid pointer to a timespec; remaining time unused with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setup_never_fails_hard_and_names_what_it_could_not_do() {
        let cfg = RtConfig {
            lock_memory: false,
            prefault_stack_bytes: 64 * 1024,
            fifo_priority: 0,
            cpu: Some(100_000),
        };
        let w = setup(&cfg);
        assert_eq!(w.len(), 1);
        assert!(matches!(w[0], RtWarning::CpuRange(100_000)), "{w:?}");
        assert!(w[0].to_string().contains("cpu 100000"), "{w:?}");
    }

    #[test]
    fn absolute_sleep_reaches_its_deadline() {
        let t0 = now_ns();
        sleep_until_ns(t0 + 2_000_000);
        assert!(now_ns() >= t0 + 2_000_000);
    }
}
