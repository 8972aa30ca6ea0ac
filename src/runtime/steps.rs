//! Step commands waiting for the tick: a fixed-capacity FIFO the host fills as commands arrive;
//! the runtime takes at most one per nominal tick (validation and re-plan of one command, the
//! tick's bounded extra work: docs/walking.md "Steering"), the others wait for the next ticks
//! and are counted.

use crate::plan::replan::{Refusal, StepCommand};

/// Commands that may wait at once (the daemon leaves further ones in its transport's buffer).
pub const STEP_QUEUE: usize = 8;

/// A step command as received: a library command, or one its transport refused (its wire
/// format: version, mode, count, side code) with the reason and the footstep it names
/// (1-based; 0 = the command as a whole).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // inline, as everything the tick holds: no allocation
pub enum StepInput {
    Command(StepCommand),
    Refused {
        seq: u64,
        reason: Refusal,
        index: usize,
    },
}

impl StepInput {
    /// The command's `seq`.
    pub fn seq(&self) -> u64 {
        match self {
            StepInput::Command(c) => c.seq,
            StepInput::Refused { seq, .. } => *seq,
        }
    }
}

/// The FIFO (inline storage, no allocation).
#[derive(Clone, Debug)]
pub struct StepQueue {
    /// Each input with the tick count at its arrival.
    slots: [Option<(StepInput, u64)>; STEP_QUEUE],
    head: usize,
    len: usize,
    /// Commands taken in a later tick than the one they arrived in.
    deferred: u64,
}

impl Default for StepQueue {
    fn default() -> Self {
        Self {
            slots: [const { None }; STEP_QUEUE],
            head: 0,
            len: 0,
            deferred: 0,
        }
    }
}

impl StepQueue {
    /// Commands waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No command waiting.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Room for another command.
    pub fn has_room(&self) -> bool {
        self.len < STEP_QUEUE
    }

    /// Commands so far that waited at least one tick.
    pub fn deferred(&self) -> u64 {
        self.deferred
    }

    /// Adds `input` arriving before tick `tick` (the count of ticks done); false (not taken)
    /// when the queue is full.
    pub fn push(&mut self, input: &StepInput, tick: u64) -> bool {
        if !self.has_room() {
            return false;
        }
        let k = (self.head + self.len) % STEP_QUEUE;
        match self.slots.get_mut(k) {
            Some(slot) => {
                *slot = Some((*input, tick));
                self.len += 1;
                true
            }
            None => false,
        }
    }

    /// The oldest command, taken in tick `tick` (counted as deferred when it arrived earlier).
    pub fn pop(&mut self, tick: u64) -> Option<StepInput> {
        if self.len == 0 {
            return None;
        }
        let (input, arrived) = self.slots.get_mut(self.head)?.take()?;
        self.head = (self.head + 1) % STEP_QUEUE;
        self.len -= 1;
        if arrived < tick {
            self.deferred += 1;
        }
        Some(input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::replan::StepMode;

    fn stop(seq: u64) -> StepInput {
        StepInput::Command(StepCommand::new(seq, StepMode::Stop))
    }

    #[test]
    fn first_in_first_out_bounded_and_the_waits_counted() {
        let mut q = StepQueue::default();
        for k in 0..STEP_QUEUE as u64 {
            assert!(q.push(&stop(k + 1), 5));
        }
        assert!(!q.has_room());
        assert!(!q.push(&stop(99), 5), "full: not taken");
        assert_eq!(q.len(), STEP_QUEUE);
        // Taken one per tick from tick 5 on: the first in its own tick, the others later.
        for k in 0..STEP_QUEUE as u64 {
            assert_eq!(q.pop(5 + k).map(|c| c.seq()), Some(k + 1));
        }
        assert_eq!(q.pop(20), None);
        assert_eq!(q.deferred(), STEP_QUEUE as u64 - 1);
        // Wrapping around the ring keeps the order.
        let r = StepInput::Refused {
            seq: 3,
            reason: Refusal::Side,
            index: 2,
        };
        assert!(q.push(&stop(1), 30) && q.push(&r, 30));
        let first = q.pop(30).map(|c| c.seq());
        assert_eq!((first, q.pop(30), q.len()), (Some(1), Some(r), 0));
        assert_eq!(
            q.deferred(),
            STEP_QUEUE as u64 - 1,
            "same tick: not deferred"
        );
    }
}
