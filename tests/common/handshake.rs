//! The plant side of the lockstep handshake, for the tests that run dcmwalkd against a plant of
//! their own (`#[path = "common/handshake.rs"] mod handshake;`).
use core::time::Duration;
use dcmwalk_ipc::lockstep::{Inbox, IpcNode, Outbox};
use dcmwalk_ipc::{CommandBlock, SensorBlock, WaitMode, CMD_FLAG_HELLO, SENSOR_FLAG_HELLO};
use std::time::Instant;

/// Sends the hello built from `first` (its flags replaced by `SENSOR_FLAG_HELLO`) until the
/// daemon answers it (`c` then holds the answer). Panics after 60 s, or when `alive` says the
/// daemon is gone, with the text `why()` gives (its stderr).
pub fn handshake(
    node: &IpcNode,
    sensor: &Outbox<SensorBlock>,
    command: &Inbox<CommandBlock>,
    first: &SensorBlock,
    c: &mut CommandBlock,
    mut alive: impl FnMut() -> bool,
    why: impl Fn() -> String,
) {
    let hello = SensorBlock {
        flags: SENSOR_FLAG_HELLO,
        ..*first
    };
    let t0 = Instant::now();
    loop {
        sensor.send(&hello, true).expect("send hello");
        let got = command.wait_one(
            node,
            c,
            WaitMode::Hybrid,
            Duration::from_micros(50),
            Duration::from_millis(20),
        );
        if got.is_ok() && c.seq == 0 && c.flags & CMD_FLAG_HELLO != 0 {
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60) && alive(),
            "no handshake answer: {}",
            why()
        );
    }
}
