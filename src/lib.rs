//! dcmwalk: whole-body DCM/VRP walking controller (the method: `docs/method.md`).
pub mod alloc_count;
#[cfg(feature = "daemon")]
pub mod bin_support;
pub mod contact;
pub mod control;
pub mod controller;
pub mod estimate;
pub mod geom;
pub mod linalg;
pub mod lipm;
pub mod model;
pub mod plan;
pub mod rbd;
pub mod robot;
pub mod runtime;
pub mod safety;
pub mod sim;
