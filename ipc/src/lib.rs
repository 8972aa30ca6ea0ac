//! Shared-memory blocks between the dcmwalk controller and its plant, their versioned iceoryx2
//! type names, the service names, the layout table, and the controller side of the lockstep
//! protocol (see `ipc/README.md`).
//!
//! The blocks are plain `#[repr(C)]` data (no pointers, arrays wrapped in structs) mirrored
//! field by field in `harness/dcmwalk_harness/ipc_types.py`; both sides check the golden table
//! `ipc/layout.txt`.
pub mod blocks;
pub mod layout;
pub mod lockstep;

pub use blocks::*;
pub use lockstep::{ControllerPort, LinkError, LockstepConfig, SetupError, WaitMode};
