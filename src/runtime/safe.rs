//! The safe state: once a fault latches, joint damping for `safe_damping_ms` of plant time
//! (`t_sim`; a sample without a finite `t_sim` counts one period), then zero torque.

use super::sensors::{Command, CommandMode};
use super::supervisor::{Fault, SafetyConfig};

/// The latched fault and the plant time since it (no allocation, `Copy`).
#[derive(Clone, Copy, Debug, Default)]
pub struct Safe {
    pub fault: Option<Fault>,
    /// Plant time of the faulty tick (s).
    t_fault: f64,
    /// Plant time since the fault (s).
    elapsed_s: f64,
    started: bool,
}

impl Safe {
    /// Latches `f` (the first fault wins) at plant time `t_sim` (`t_prev` + `period_s` when
    /// `t_sim` is not finite).
    pub fn latch(&mut self, f: Fault, t_sim: f64, t_prev: f64, period_s: f64) {
        if self.fault.is_none() {
            self.fault = Some(f);
            self.t_fault = if t_sim.is_finite() {
                t_sim
            } else {
                t_prev + period_s
            };
            self.elapsed_s = 0.0;
            self.started = false;
        }
    }

    /// The safe command of an `NJ`-joint robot answering `seq` at plant time `t_sim`.
    pub fn command<const NJ: usize>(
        &mut self,
        seq: u64,
        t_sim: f64,
        period_s: f64,
        cfg: &SafetyConfig,
        status: u32,
    ) -> Command<NJ> {
        if !self.started {
            self.started = true;
        } else if t_sim.is_finite() && t_sim >= self.t_fault {
            self.elapsed_s = t_sim - self.t_fault;
        } else {
            self.elapsed_s += period_s;
        }
        // 1 ns of slack: plant times are sums of binary fractions of the step.
        let damping = self.elapsed_s + 1e-9 < cfg.safe_damping_ms as f64 * 1e-3;
        Command {
            seq,
            mode: CommandMode::Damping,
            status,
            tau: [0.0; NJ],
            kd: [if damping { cfg.safe_damping } else { 0.0 }; NJ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(ms: u64) -> SafetyConfig {
        SafetyConfig {
            safe_damping: 0.05,
            safe_damping_ms: ms,
            ..crate::robot::RobotDescription::hoap2()
                .expect("models/hoap2.toml")
                .safety
        }
    }

    /// Damping lasts `safe_damping_ms` of plant time whatever the tick period: 1 ms ticks
    /// damp 30 ticks, 0.5 ms ticks 60, 2 ms ticks 15 (the tick-count rule gave 30 each).
    #[test]
    fn safe_damping_lasts_its_time_not_a_tick_count() {
        for (dt, damped) in [(1e-3, 30), (0.5e-3, 60), (2e-3, 15)] {
            let mut safe = Safe::default();
            let t0 = 1.234;
            safe.latch(Fault::PlantMissing, t0, t0 - dt, dt);
            let n = (0..200)
                .map(|k| safe.command::<20>(k, t0 + k as f64 * dt, dt, &cfg(30), 10))
                .take_while(|c| c.kd[0] > 0.0)
                .count();
            assert_eq!(n, damped, "dt {dt}");
        }
    }

    /// A non-finite plant time counts one period per tick; every joint is damped.
    #[test]
    fn safe_damping_without_plant_time_counts_periods() {
        let mut safe = Safe::default();
        safe.latch(Fault::PlantMissing, f64::NAN, 0.0, 1e-3);
        let n = (0..100)
            .map(|k| safe.command::<29>(k, f64::NAN, 1e-3, &cfg(20), 1))
            .take_while(|c| c.kd.iter().all(|&k| k > 0.0))
            .count();
        assert_eq!(n, 20);
        let c = safe.command::<29>(100, f64::NAN, 1e-3, &cfg(20), 1);
        assert_eq!(
            (c.mode, c.status, c.tau),
            (CommandMode::Damping, 1, [0.0; 29])
        );
    }
}
