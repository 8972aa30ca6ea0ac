//! Shared-memory block types between the controller and the plant (filled in by the IPC issue).
