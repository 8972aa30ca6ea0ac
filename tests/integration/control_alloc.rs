//! `Controller::tick` allocates nothing on the heap (counting global allocator, armed on this
//! thread only): around every phase change of the flat and stairs plans and while standing,
//! with every real-time distribution rule and both VRP indices. The QP comparison rule is the
//! documented exception: it allocates in double support, and this test shows that too.
#[allow(unused_imports)] // `common` re-exports plant helpers this test does not use
use crate::common;

use crate::common::*;
use dcmwalk::alloc_count::{count_in, installed};
use dcmwalk::control::{ControlConfig, DistributionRule, Gains, VrpIndex};
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::{Plan, Support};
use dcmwalk::rbd::RobotState;

const RT_RULES: [DistributionRule; 3] = [
    DistributionRule::VrpLever,
    DistributionRule::Uniform,
    DistributionRule::DcmGeneralizedInverse,
];

/// The paper's crouch for `scenario` with small joint velocities (so every velocity term of
/// the tick is non-zero).
fn state(scenario: Scenario) -> RobotState<NJ> {
    let legs = match scenario {
        Scenario::Stairs => (-35.0, 70.0, -35.0),
        _ => (-30.0, 60.0, -30.0),
    };
    let mut s = crouch_state(&hoap2(), legs);
    for (j, v) in s.theta_dot.iter_mut().enumerate() {
        *v = 0.01 * (j as f64).sin();
    }
    s
}

fn controller(
    scenario: Scenario,
    distribution: DistributionRule,
    vrp_index: VrpIndex,
) -> Controller<NJ, NV> {
    let cfg = ControllerConfig {
        scenario,
        control: ControlConfig {
            distribution,
            vrp_index,
            ..Default::default()
        },
        walk: None,
        fitted_timing: None,
    };
    Controller::new(common::hoap2_spec(), cfg, &state(scenario)).expect("setup")
}

/// Plan times 1 ms before, at and 1 ms after every DCM phase start, lift-off and touch-down,
/// and after the end.
fn tick_times(plan: &Plan) -> Vec<f64> {
    let mut changes: Vec<f64> = plan.phases().iter().map(|p| p.t_start).collect();
    for s in plan.swings() {
        changes.extend([s.t_lift, s.t_touch]);
    }
    changes.push(plan.duration() + 0.1);
    let mut ts: Vec<f64> = changes
        .iter()
        .flat_map(|t| [t - 1e-3, *t, t + 1e-3])
        .filter(|t| *t >= 0.0)
        .collect();
    ts.sort_by(f64::total_cmp);
    ts
}

/// Ticks `c` at `ts` (after one warm-up tick outside the count); returns the allocations
/// counted and the supports seen.
fn count_ticks(c: &mut Controller<NJ, NV>, s: &RobotState<NJ>, ts: &[f64]) -> (u64, Vec<Support>) {
    c.tick(0.0, s).expect("warm-up tick");
    let mut seen = Vec::new();
    let mut allocations = 0;
    for &t in ts {
        let (res, n) = count_in(|| c.tick(t, s));
        res.unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
        allocations += n;
        let support = c.report().support;
        if !seen.contains(&support) {
            seen.push(support);
        }
    }
    (allocations, seen)
}

#[test]
fn controller_tick_allocates_nothing_across_every_phase_change() {
    assert!(installed(), "the counting allocator must see a Vec");
    for scenario in [Scenario::Flat, Scenario::Stairs] {
        for rule in RT_RULES {
            for index in [VrpIndex::Desired, VrpIndex::Reference] {
                let mut c = controller(scenario, rule, index);
                let ts = tick_times(c.plan().expect("a walking plan"));
                let (n, seen) = count_ticks(&mut c, &state(scenario), &ts);
                let what = format!("{scenario:?}, {rule:?}, {index:?}");
                assert_eq!(seen.len(), 3, "{what}: supports seen {seen:?}");
                assert!(
                    c.report().finished,
                    "{what}: the last tick is after the end"
                );
                assert_eq!(n, 0, "{what}: {n} heap allocations in {} ticks", ts.len());
            }
        }
    }
    let mut c = controller(
        Scenario::Stand,
        DistributionRule::VrpLever,
        VrpIndex::Desired,
    );
    let ts: Vec<f64> = (0..50).map(|k| 0.1 * k as f64).collect();
    let (n, seen) = count_ticks(&mut c, &state(Scenario::Stand), &ts);
    assert_eq!(seen, [Support::Both]);
    assert_eq!(n, 0, "standing: {n} heap allocations");
}

/// The stabilizer extras (DCM integral, CoP hold, landing with forces measured) allocate
/// nothing either; the ticks hold the VRP, bound the integral and land early at least once
/// (the integral without the hold: a held VRP freezes it).
#[test]
fn controller_tick_with_the_stabilizer_extras_allocates_nothing() {
    assert!(installed(), "the counting allocator must see a Vec");
    let (mut held, mut bounded, mut landed) = (false, false, false);
    for cop_hold in [false, true] {
        let cfg = ControllerConfig {
            scenario: Scenario::Flat,
            control: ControlConfig {
                gains: Gains {
                    k_xi: 100.0,
                    xi_leak: 1.0,
                    xi_max: 1e-6,
                    cop_hold,
                    landing: true,
                    ..Gains::robust()
                },
                ..Default::default()
            },
            walk: None,
            fitted_timing: None,
        };
        let s = state(Scenario::Flat);
        let mut c = Controller::<NJ, NV>::new(common::hoap2_spec(), cfg, &s).expect("setup");
        let ts = tick_times(c.plan().expect("a walking plan"));
        c.set_foot_forces(50.0, 50.0);
        c.tick(0.0, &s).expect("warm-up tick");
        let mut allocations = 0;
        for &t in &ts {
            let (res, n) = count_in(|| c.tick(t, &s));
            res.unwrap_or_else(|e| panic!("tick at t = {t}: {e}"));
            allocations += n;
            let r = c.report();
            (held, bounded, landed) = (
                held || r.vrp_held,
                bounded || r.dcm_integral_saturated,
                landed || r.early_touchdown,
            );
        }
        assert_eq!(
            allocations,
            0,
            "cop_hold {cop_hold}: {allocations} heap allocations in {} ticks",
            ts.len()
        );
    }
    assert!(
        held && bounded && landed,
        "held {held}, bounded {bounded}, landed {landed}"
    );
}

/// The exception the docs state: the QP rule (comparison only) allocates in double support.
#[test]
fn the_qp_comparison_rule_allocates() {
    assert!(installed(), "the counting allocator must see a Vec");
    let mut c = controller(Scenario::Flat, DistributionRule::Qp, VrpIndex::Desired);
    let (n, seen) = count_ticks(&mut c, &state(Scenario::Flat), &[0.0]);
    assert_eq!(seen, [Support::Both]);
    assert!(n > 0, "the QP rule is documented as allocating");
}
