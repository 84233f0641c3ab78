//! The parts of the plant service that are plain logic, each with one job,
//! so they can be tested without iceoryx2; the `plant` binary only wires
//! them to its ports:
//!
//! - [`clock`]: when tick k is published, collected, concluded or held
//!   (lock-step or real-time);
//! - [`arbiter`]: which controller instance's answer counts for tick k, and
//!   when the fallback takes over;
//! - [`fallback`]: the plant's own PD on its truth estimate and the last
//!   attitude command;
//! - [`physics`]: the vehicle, its sensors and what was applied.

pub mod arbiter;
pub mod clock;
pub mod fallback;
pub mod physics;
