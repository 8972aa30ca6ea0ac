//! The walk as data (the daemon's `[walk]` table, docs/walking.md "Gaits as data"): a paper
//! preset, a gait, or an explicit footstep list, plus the terrain. [`WalkConfig::resolve`]
//! turns it, against the initial feet, into footsteps, per-step timing and terrain boxes
//! ([`ResolvedWalk`]) and validates it: leg reach from the model's kinematics ([`LegReach`]),
//! step length / width / height / yaw limits, overlapping soles, timing that does not fit.
//! Every error names the field or the footstep index ([`WalkError`]). Setup code (allocates,
//! no I/O), except the step rules ([`check_step`]), which the tick runs on step commands.
//!
//! By concern: [`schema`] (the `[walk]` table), `resolve` (the walk into footsteps and timing),
//! `gait` (the gait fields as footsteps), `terrain` (boxes, clearance), `soles` (sole rectangles and their gaps), `rules` (the
//! per-footstep rules), `crouch` (the posture a walk is planned in), `error`; the reach along a
//! plan is `crate::plan::reach`; the JSON for the harness is the CLI's (`dcmwalk plan --json`).
mod crouch;
mod error;
mod gait;
mod resolve;
mod rules;
pub mod schema;
mod soles;
mod terrain;

pub use super::reach::{leg_extension, LegExtension, LegReach};
pub use crouch::{resolve_in_posture, resolve_nominal};
pub use error::WalkError;
pub use resolve::{ResolvedWalk, MAX_REST_S};
pub use rules::{check_step, swing_for, StepCheck, StepViolation};
pub use schema::{BoxSpec, Crouch, FootstepSpec, Preset, WalkConfig, WalkLimits};
pub use soles::{quad_gap, sole_gap};
pub use terrain::{swing_clearance, swing_height_for_clearance, SwingClearance};
