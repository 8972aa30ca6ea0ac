//! One tick as the daemon's telemetry writers take it (the ring's element): the runtime's
//! record of the tick and the loop's own figures of it.

use dcmwalk::runtime::TickRecord;

/// One tick of an `NJ`-joint robot as recorded.
#[derive(Clone, Copy, Debug, Default)]
pub struct Record<const NJ: usize> {
    /// What the runtime did (`dcmwalk::runtime::Runtime::record`).
    pub tick: TickRecord<NJ>,
    /// Sample receipt to command sent (ns).
    pub compute_ns: u64,
    /// Free-running: wake-up minus deadline; lockstep: time spent waiting for the sample.
    pub wake_ns: u64,
    /// Periods missed between samples so far, and the longest gap so far (ns).
    pub misses: u64,
    pub gap_max_ns: u64,
}
