//! The daemon's one real-time loop, an adapter around the library runtime
//! (`dcmwalk::runtime`): a [`Pacer`] (lockstep: wait for each sample and answer it;
//! free-running: absolute-deadline periods, the newest sample) hands each sample to
//! [`Daemon::tick`]: the step commands received on the steps service offered to the runtime,
//! the sample converted (`dcmwalk::bin_support::wire`), `Runtime::step` (supervisor → state source → controller
//! → command), the command sent, the live counters, the telemetry (the iceoryx2 block and the
//! record for the writer thread). The loop ends with a typed [`Exit`] and [`Daemon::stop`]
//! sends the final safe command.
//!
//! The loop (waits, ticks, sends, telemetry) runs with the slab allocator enabled
//! (`rtalloc`): it makes no heap allocation; iceoryx2's one small allocation per publish (the
//! command and the telemetry block: two per tick) comes from a fixed slab. The counts are
//! reported (`SUMMARY`, `SNAPSHOT`).
use crate::config::LoopConfig;
use crate::record::Record;
use crate::rtalloc;
use crate::sinks::{Event, Sinks};
use crate::stats::Live;
use dcmwalk::bin_support::rt;
use dcmwalk::bin_support::wire::{self, LoopFigures};
use dcmwalk::runtime::{CommandMode, Fault, Runtime};
use dcmwalk_ipc::lockstep::{Inbox, Outbox};
use dcmwalk_ipc::{
    ControllerPort, LinkError, SensorBlock, StepCommandBlock, TelemetryBlock, SENSOR_FLAG_HELLO,
    SENSOR_FLAG_SHUTDOWN,
};
use std::sync::Arc;

pub use dcmwalk::bin_support::pacer::*;

/// Everything the loop owns, for an `NJ`-joint model (`NV = NJ + 6`).
pub struct Daemon<const NJ: usize, const NV: usize> {
    pub runtime: Runtime<NJ, NV>,
    pub port: ControllerPort,
    pub telemetry: Outbox<TelemetryBlock>,
    /// Step commands (`dcmwalk/<instance>/steps`), read each tick; `None`: not opened.
    pub steps: Option<Inbox<StepCommandBlock>>,
    pub sinks: Sinks<NJ>,
    pub live: Arc<Live>,
    loop_cfg: LoopConfig,
    /// Receipt time of the previous sample (or of the handshake answer).
    last_rx_ns: u64,
    heap0: u64,
    slab0: u64,
}

impl<const NJ: usize, const NV: usize> Daemon<NJ, NV> {
    /// Assembles the loop's state (setup; the handshake is done, the runtime set up on it).
    pub fn new(
        runtime: Runtime<NJ, NV>,
        port: ControllerPort,
        telemetry: Outbox<TelemetryBlock>,
        sinks: Sinks<NJ>,
        live: Arc<Live>,
        loop_cfg: LoopConfig,
    ) -> Self {
        Self {
            runtime,
            port,
            telemetry,
            steps: None,
            sinks,
            live,
            loop_cfg,
            last_rx_ns: rt::now_ns(),
            heap0: 0,
            slab0: 0,
        }
    }

    /// One tick for sample `s` (already received): the step commands received, the runtime's
    /// step, the command sent, the counters, the telemetry. No heap allocation (two slab ones:
    /// the two publishes), no lock, no panic path; its I/O is the two publishes to shared
    /// memory and the command's notification.
    fn tick(&mut self, s: &SensorBlock, t_rx_ns: u64, wake_ns: u64) -> Result<(), LinkError> {
        self.poll_steps();
        let cmd = *self.runtime.step(&wire::sensors::<NJ>(s));
        if let Some(f) = self.runtime.tick_fault() {
            self.on_fault(s.seq, f);
        }
        let compute_ns = rt::now_ns().saturating_sub(t_rx_ns);
        self.port
            .send_command(&wire::command_block(&cmd, compute_ns))?;
        self.count(cmd.mode, compute_ns, wake_ns);
        self.publish(compute_ns, wake_ns);
        Ok(())
    }

    /// The step commands pending on the service, as many as the runtime's queue takes (it
    /// applies at most one per tick; the others stay in the service's buffer).
    fn poll_steps(&mut self) {
        let Some(inbox) = &self.steps else { return };
        let mut b = StepCommandBlock::default();
        while self.runtime.step_room() {
            match inbox.take_one(&mut b) {
                Ok(true) => {
                    if !self.runtime.offer_step(&wire::step_input(&b)) {
                        break;
                    }
                }
                _ => break,
            }
        }
    }

    /// A fault of this tick: the live status (the latched fault's code) and the logger.
    fn on_fault(&mut self, seq: u64, f: Fault) {
        let latched = self.runtime.fault().unwrap_or(f);
        Live::set(&self.live.status, latched.code() as u64);
        self.sinks.event(Event::Fault { seq, fault: f });
    }

    /// The live counters after the answer: last seq, ticks, timings, overruns, faulted ticks.
    fn count(&mut self, mode: CommandMode, compute_ns: u64, wake_ns: u64) {
        let live = &*self.live;
        if let Some(seq) = self.runtime.last_seq() {
            Live::set(&live.last_seq, seq);
        }
        if mode == CommandMode::Damping {
            Live::add(&live.faulted_ticks, 1);
        }
        Live::add(&live.ticks, 1);
        live.compute.record(compute_ns);
        live.wake.record(wake_ns);
        if compute_ns > self.loop_cfg.period_us * 1000 {
            Live::add(&live.overruns, 1);
            let seq = self.runtime.record().seq;
            self.sinks.event(Event::Overrun { seq, compute_ns });
        }
    }

    /// The tick's telemetry: the record for the writer and the iceoryx2 block (best effort).
    fn publish(&mut self, compute_ns: u64, wake_ns: u64) {
        let misses = Live::get(&self.live.misses);
        let gap_max_ns = Live::get(&self.live.gap_max_ns);
        let tick = *self.runtime.record();
        let figures = LoopFigures {
            compute_ns,
            misses,
            gap_max_ns,
        };
        let tel = wire::telemetry_block(&tick, figures);
        self.sinks.record(Record {
            tick,
            compute_ns,
            wake_ns,
            misses,
            gap_max_ns,
        });
        // Telemetry is best effort: a failed publish is not a link failure of the pair.
        let _ = self.telemetry.send(&tel, false);
    }

    fn done(&self) -> bool {
        self.loop_cfg.max_ticks > 0 && Live::get(&self.live.ticks) >= self.loop_cfg.max_ticks
    }

    /// Stall accounting of a sample received at `t_rx_ns`: the gap since the previous one
    /// (lockstep: since the handshake answer for the first), its missed periods, the longest.
    fn account_gap(&mut self, t_rx_ns: u64) {
        let gap = t_rx_ns.saturating_sub(self.last_rx_ns);
        self.last_rx_ns = t_rx_ns;
        let live = &*self.live;
        let missed = missed_periods(gap, self.loop_cfg.period_us * 1000);
        if missed > 0 {
            Live::add(&live.misses, missed);
        }
        if gap > Live::get(&live.gap_max_ns) {
            Live::set(&live.gap_max_ns, gap);
        }
    }

    /// The loop, until an [`Exit`]. The slab allocator serves the thread's small allocations
    /// and the heap/slab counts go to `live` at the end.
    pub fn run(&mut self, pacer: &mut Pacer) -> Exit {
        let (heap0, slab0) = (rtalloc::heap_count(), rtalloc::slab_count());
        (self.heap0, self.slab0) = (heap0, slab0);
        rtalloc::enter_rt();
        rtalloc::arm();
        self.last_rx_ns = rt::now_ns();
        let exit = self.run_inner(pacer);
        rtalloc::disarm();
        rtalloc::leave_rt();
        Live::set(&self.live.heap_in_loop, rtalloc::heap_count() - heap0);
        Live::set(&self.live.slab_in_loop, rtalloc::slab_count() - slab0);
        Live::set(&self.live.interrupts, self.port.interrupts());
        exit
    }

    fn run_inner(&mut self, pacer: &mut Pacer) -> Exit {
        let mut s = SensorBlock::default();
        let mut k: u32 = 0;
        loop {
            if self.done() {
                return Exit::MaxTicks;
            }
            let (t_rx_ns, wake_ns) = match pacer.next(&self.port, &mut s, &self.live.overruns) {
                Next::Exit(e) => return e,
                Next::Idle => continue,
                Next::Sample { t_rx_ns, wake_ns } => (t_rx_ns, wake_ns),
            };
            if s.flags & SENSOR_FLAG_SHUTDOWN != 0 {
                return Exit::PlantShutdown;
            }
            if s.flags & SENSOR_FLAG_HELLO != 0 {
                // The plant repeats its hello until it sees our answer: answer each.
                if let Err(e) = self.port.answer_hello() {
                    return Exit::Link(e);
                }
                self.last_rx_ns = t_rx_ns;
                continue;
            }
            self.account_gap(t_rx_ns);
            if let Err(e) = self.tick(&s, t_rx_ns, wake_ns) {
                return Exit::Link(e);
            }
            k = k.wrapping_add(1);
            if k.is_multiple_of(64) {
                self.update_counts();
            }
        }
    }

    /// The interrupt and allocation counts so far, for a SNAPSHOT during the run.
    fn update_counts(&self) {
        Live::set(&self.live.interrupts, self.port.interrupts());
        Live::set(
            &self.live.heap_in_loop,
            rtalloc::heap_count().saturating_sub(self.heap0),
        );
        Live::set(
            &self.live.slab_in_loop,
            rtalloc::slab_count().saturating_sub(self.slab0),
        );
    }

    /// After the loop: one last safe command (damping), answering the pending sample if there
    /// is one, else the next seq; then the shutdown notice unless the plant already stopped.
    pub fn stop(&mut self, exit: Exit) {
        if exit == Exit::PlantShutdown {
            return;
        }
        let mut seq = self.runtime.last_seq().map_or(1, |l| l + 1);
        let mut s = SensorBlock::default();
        if let Ok(true) = self.port.poll_latest_sensor(&mut s) {
            if s.flags & (SENSOR_FLAG_HELLO | SENSOR_FLAG_SHUTDOWN) == 0 {
                seq = s.seq;
            }
        }
        if exit == Exit::PlantMissing {
            self.runtime.plant_missing(seq);
        }
        let cmd = self.runtime.final_command(seq);
        let _ = self.port.send_command(&wire::command_block(&cmd, 0));
        let _ = self.port.send_shutdown(seq);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missed_periods_of_a_gap() {
        assert_eq!(missed_periods(0, 1_000_000), 0);
        assert_eq!(missed_periods(1_000_000, 1_000_000), 0);
        assert_eq!(missed_periods(1_000_001, 1_000_000), 1);
        assert_eq!(missed_periods(50_000_000, 1_000_000), 49);
        assert_eq!(missed_periods(50_000_000, 500_000), 99);
    }

    #[test]
    fn exit_codes_are_the_documented_ones() {
        assert_eq!(Exit::MaxTicks.code(), 0);
        assert_eq!(Exit::PlantShutdown.code(), 0);
        assert_eq!(Exit::Signal.code(), 0);
        assert_eq!(Exit::PlantMissing.code(), 3);
        assert_eq!(Exit::Link(LinkError::Send).code(), 3);
        assert_eq!(Exit::Link(LinkError::Wait).name(), "link_error");
    }
}
