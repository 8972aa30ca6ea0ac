//! `Plan::sample` allocates nothing: a counting global allocator watches this thread while
//! the flat, stairs and heel-to-toe plans are sampled every 1 ms over their whole length,
//! plus odd times (NaN, ±∞, negative, huge).

#[allow(unused_imports)]
use crate::common;

use dcmwalk::plan::*;
use nalgebra::Vector3;

/// Counts allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    dcmwalk::alloc_count::count_in(f).1
}

#[test]
fn sample_allocates_nothing() {
    let initial = common::hoap2_initial_feet();
    let c0 = initial.midpoint_w() + Vector3::new(-0.0123, 0.0004, 0.240);
    let flat_steps = flat(&FlatParams::paper(initial)).unwrap();
    let stairs_steps = stairs(&StairsParams::paper(initial, &common::hoap2_sole())).unwrap();
    let ht = PlanParams {
        heel_to_toe: Some(HeelToe::default()),
        ..PlanParams::flat(0.240, common::G)
    };
    let plans = [
        Plan::new(
            &PlanParams::flat(0.240, common::G),
            &initial,
            &flat_steps,
            &c0,
        )
        .unwrap(),
        Plan::new(
            &PlanParams::stairs(0.240, common::G),
            &initial,
            &stairs_steps,
            &c0,
        )
        .unwrap(),
        Plan::new(&ht, &initial, &flat_steps, &c0).unwrap(),
    ];
    // Setup too: Plan::new fills inline arrays, no heap.
    let mut built = None;
    let n_new = allocations(|| built = Some(Plan::new(&ht, &initial, &stairs_steps, &c0)));
    assert_eq!(n_new, 0, "Plan::new allocated {n_new} times");
    assert!(built.is_some_and(|p| p.is_ok()));
    eprintln!("size_of::<Plan>() = {} bytes", std::mem::size_of::<Plan>());
    // The oracle itself: a Vec made inside the watch is counted.
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);

    let mut n_samples = 0usize;
    let mut acc = 0.0;
    let n = allocations(|| {
        for plan in &plans {
            let ticks = ((plan.duration() + 1.0) / 1e-3) as usize;
            for k in 0..=ticks {
                let s = plan.sample(k as f64 * 1e-3);
                acc += s.xi_w.x + s.left.r_w.z + s.right.v_w.z;
                n_samples += 1;
            }
            for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 1e300] {
                let s = plan.sample(t);
                acc += s.r_vrp_w.y;
                n_samples += 1;
            }
        }
    });
    std::hint::black_box(acc);
    assert_eq!(n, 0, "sample() allocated {n} times in {n_samples} calls");
    assert!(n_samples > 10_000);
}
