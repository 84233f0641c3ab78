//! Vehicle dynamics of quadmpc (thesis chapter 3, corrected as in docs/thesis.md,
//! 'Corrections').
//!
//! Frames: world z up, body x forward / y left / z up, ZYX Euler angles.
//! The thesis writes its model z-down; in our frame thrust acts along +z body
//! and gravity along −z world, which flips the signs of eq. 3.40 but not the
//! rotational equations (Euler's equations hold in any right-handed frame).
//!
//! Rotor numbering keeps the thesis mixer (eq. 3.33) unchanged in our frame:
//! rotor 1 aft (−x), 2 right (−y), 3 forward (+x), 4 left (+y); rotors 1 and 3
//! turn clockwise seen from above, so their drag torque on the body is +z.

mod attitude;
mod dryden;
mod envelope;
mod integrate;
mod kinematics;
mod mixer;
mod plant;
mod rigid_body;
mod sensors;
mod wind;

pub use attitude::{
    AttitudeCoefficients, attitude_dynamics, attitude_jacobians, hover_linearisation,
};
pub use dryden::{AxisScale, Dryden, DrydenScales};
pub use envelope::{Divergence, check_envelope, wrap_angle};
pub use integrate::{discretise_zoh, rk4_step};
pub use kinematics::{body_rate_matrix, euler_rate_matrix, rotation};
pub use mixer::Mixer;
pub use plant::Plant;
pub use rigid_body::RigidBody;
pub use sensors::Sensors;
pub use wind::Wind;

/// rpm → rad/s.
pub const RPM_TO_RAD_S: f64 = std::f64::consts::PI / 30.0;
