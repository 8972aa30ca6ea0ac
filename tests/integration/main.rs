//! The integration tests of the `dcmwalk` package, one test binary (the library's generic code
//! compiled and the dependencies linked once, not once per file): each file is a module; run one
//! with `cargo test --test integration NAME::` (e.g. `plan_fit::`). The tests that need the
//! project's Python venv are ignored with a reason that starts "venv:" (venv/mod.rs);
//! harness/check runs them by their files' module filters.

/// The counting allocator of the zero-allocation tests (`dcmwalk::alloc_count`: it counts per
/// thread, so the tests of every module share it).
#[global_allocator]
static GLOBAL: dcmwalk::alloc_count::CountingAlloc = dcmwalk::alloc_count::CountingAlloc;

mod common;
mod control_common;
mod golden;
mod lockstep;
mod venv;

mod alloc_rbd;
mod control_alloc;
mod control_ds_offset;
mod control_foot_damping;
mod control_ik;
mod control_limits;
mod control_limits_loop;
mod control_stabilizer;
mod control_stages;
mod controller_blind;
mod controller_blind_loop;
mod controller_handover;
mod controller_loop;
mod daemon_cli;
mod daemon_replay;
mod daemon_robot_run;
mod daemon_robots;
mod estimate;
mod g1bridge_cli;
mod ipc_stand;
mod pacer_wake;
mod plan_adjust;
mod plan_adjust_controller;
mod plan_adjust_replan;
mod plan_adjust_swing;
mod plan_adjust_terrain;
mod plan_adjust_tick;
mod plan_alloc;
mod plan_fit;
mod plan_gaits;
mod plan_replan;
mod plan_sole_from_description;
mod plan_stairs;
mod plan_toe_off;
mod plan_walk;
mod plan_walk_config;
mod rbd_centroidal;
mod rbd_cli;
mod rbd_fd;
mod rbd_golden;
mod rbd_golden_robots;
mod rbd_identities;
mod rbd_model;
mod robot_angles;
mod robot_description;
mod robot_spec;
mod robots;
mod rt_soak;
mod runtime_alloc;
