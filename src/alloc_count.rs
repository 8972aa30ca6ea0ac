//! A counting global allocator: counts the allocations (`alloc`, `alloc_zeroed`, `realloc`) made
//! on a thread while that thread has it armed. The zero-allocation tests use it (the controller's
//! tick, the planner, the rigid-body kernels, the library runtime's step: `tests/integration/*_alloc.rs`,
//! `tests/integration/controller_loop.rs`); the daemon does not — its figures `heap_in_loop` /
//! `slab_in_loop` (and `allocations_in_ticks` = `heap_in_loop`) come from its own slab
//! allocator (`src/bin/dcmwalkd/rtalloc.rs`), which counts the same way. Install it in a test
//! or binary with
//! `#[global_allocator] static A: dcmwalk::alloc_count::CountingAlloc = dcmwalk::alloc_count::CountingAlloc;`
//! (deallocations are not counted: freeing setup memory in a tick would be a bug the next
//! allocation shows anyway).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The allocator: `System` plus a per-thread counter.
pub struct CountingAlloc;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

#[inline]
fn note() {
    // `try_with`: the allocator may run while thread-locals are torn down.
    let _ = ARMED.try_with(|a| {
        if a.get() {
            let _ = COUNT.try_with(|n| n.set(n.get() + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to `System`.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(p, l, n) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

/// Starts counting on this thread (the count keeps running totals across arm/disarm).
#[inline]
pub fn arm() {
    let _ = ARMED.try_with(|a| a.set(true));
}

/// Stops counting on this thread.
#[inline]
pub fn disarm() {
    let _ = ARMED.try_with(|a| a.set(false));
}

/// Allocations counted on this thread so far.
#[inline]
pub fn count() -> u64 {
    COUNT.try_with(|n| n.get()).unwrap_or(0)
}

/// Runs `f` armed and returns its result with the number of allocations it made on this thread.
pub fn count_in<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = count();
    arm();
    let r = f();
    disarm();
    (r, count() - before)
}

/// True when [`CountingAlloc`] is the global allocator (a `Vec` allocation is seen): a test
/// asserting zero allocations must first check this, or it could not fail.
pub fn installed() -> bool {
    let (v, n) = count_in(|| std::hint::black_box(Vec::<u8>::with_capacity(16)));
    drop(v);
    n == 1
}
