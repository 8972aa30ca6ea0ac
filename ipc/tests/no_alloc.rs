//! Heap use of the per-tick controller calls, counted by a global allocator around 1000
//! in-process round trips after a warm-up: `wait_sensor` allocates nothing; `send_command`
//! makes exactly one small allocation, inside iceoryx2 0.10 itself (`Publisher::loan_uninit`
//! wraps every loaned chunk in a reference-counted `ChunkMutSharedState`; `send_copy` loans the
//! same way, and there is no other send path). The test pins that count so any further
//! allocation fails it. Also checks the seq round trip and the bounded wait.
use core::time::Duration;
use dcmwalk_ipc::lockstep::{open_node, Inbox, Outbox};
use dcmwalk_ipc::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static WAIT_ALLOCS: AtomicUsize = AtomicUsize::new(0);
static SEND_ALLOCS: AtomicUsize = AtomicUsize::new(0);
static COUNTING: AtomicBool = AtomicBool::new(false);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn tick_call_allocations_are_pinned() {
    let instance = format!("test-noalloc-{}", std::process::id());
    let cfg = LockstepConfig {
        instance: instance.clone(),
        wait: WaitMode::Hybrid,
        ..LockstepConfig::default()
    };
    let ctrl = ControllerPort::open(&cfg).expect("controller port");
    // the plant end, in the same process
    let names = ServiceNames::new(&instance);
    let node = open_node("test-plant").expect("node");
    let sensor_out: Outbox<SensorBlock> =
        Outbox::open(&node, &names.sensor, &names.sensor_event).expect("sensor outbox");
    let cmd_in: Inbox<CommandBlock> =
        Inbox::open(&node, &names.command, &names.command_event).expect("command inbox");

    let mut s = SensorBlock::default();
    let mut got = SensorBlock::default();
    let mut c = CommandBlock::default();
    let t = Duration::from_millis(500);
    // nothing sent yet: bounded wait ends in Timeout
    assert_eq!(
        ctrl.wait_sensor(&mut got, Duration::from_millis(20)),
        Err(LinkError::Timeout)
    );
    let tick = |seq: u64, s: &mut SensorBlock, got: &mut SensorBlock, c: &mut CommandBlock| {
        s.seq = seq;
        s.q.v[3] = seq as f64 * 1e-3;
        sensor_out.send(s, true).expect("send sensor");
        let a0 = ALLOCS.load(Ordering::SeqCst);
        ctrl.wait_sensor(got, t).expect("wait sensor");
        let a1 = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(got.seq, seq);
        assert_eq!(got.q.v[3], seq as f64 * 1e-3);
        let cmd = CommandBlock {
            seq: got.seq,
            mode: MODE_TORQUE,
            ..CommandBlock::default()
        };
        ctrl.send_command(&cmd).expect("send command");
        let a2 = ALLOCS.load(Ordering::SeqCst);
        WAIT_ALLOCS.fetch_add(a1 - a0, Ordering::SeqCst);
        SEND_ALLOCS.fetch_add(a2 - a1, Ordering::SeqCst);
        cmd_in
            .wait_one(&node, c, WaitMode::Hybrid, Duration::from_micros(50), t)
            .expect("wait command");
        assert_eq!(c.seq, seq);
    };
    for seq in 1..=100 {
        tick(seq, &mut s, &mut got, &mut c);
    }
    WAIT_ALLOCS.store(0, Ordering::SeqCst);
    SEND_ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for seq in 101..=1100 {
        tick(seq, &mut s, &mut got, &mut c);
    }
    COUNTING.store(false, Ordering::SeqCst);
    assert_eq!(
        WAIT_ALLOCS.load(Ordering::SeqCst),
        0,
        "wait_sensor, 1000 ticks"
    );
    assert_eq!(
        SEND_ALLOCS.load(Ordering::SeqCst),
        1000,
        "send_command, 1000 ticks: one iceoryx2 loan each"
    );
}
