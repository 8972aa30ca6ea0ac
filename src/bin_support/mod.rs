//! What the binaries share beyond the controller library (feature `daemon`, which every binary
//! requires): the pacing of a lockstep or free-running loop over the iceoryx2 controller port
//! and its typed exits ([`pacer`]: `dcmwalkd` and `dcmwalk-hold`), the process's real-time
//! set-up and monotonic clock ([`rt`]), the conversions between the iceoryx2 blocks and the
//! library runtime's types ([`wire`]: the one place they meet), the statistics of the
//! benchmark binaries ([`bench_stats`]). These do I/O or OS calls or know the wire (iceoryx2,
//! `libc`, `dcmwalk-ipc`), so they stay out of the controller library proper (`cargo check
//! --lib --no-default-features` builds without them); one library module instead of `#[path]`
//! includes keeps one copy, compiled once, with its unit tests (docs/architecture.md "Where
//! things live").
pub mod bench_stats;
pub mod pacer;
pub mod rt;
pub mod wire;
