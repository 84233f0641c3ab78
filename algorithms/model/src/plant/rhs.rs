//! The right-hand sides the plant integrates: the thesis plant (eq. 3.42)
//! and the full rigid body, each with the disturbances of the flight when
//! it has any ([`Forcing`]; `None` is the model as written).

use super::disturbances::{Forcing, drag_force};
use super::{FullState, ThesisState};
use crate::attitude::AttitudeCoefficients;
use crate::kinematics::{euler_rate_matrix, rotation};
use crate::mixer::Mixer;
use crate::rigid_body::RigidBody;
use nalgebra::{SVector, Vector3};
use shared_types::VehicleParams;

/// The ground (z = 0) carries the vehicle: it cannot sink below it.
pub(super) fn ground_contact<const N: usize>(
    x: &mut SVector<f64, N>,
    z: usize,
    vz: usize,
    horizontal: [usize; 2],
) {
    if x[z] < 0.0 {
        x[z] = 0.0;
        if x[vz] < 0.0 {
            x[vz] = 0.0;
        }
        for i in horizontal {
            x[i] = 0.0;
        }
    }
}

/// Eq. 3.42 in the z-up frame. A push's body torque adds to U2..U4; its
/// force, and the drag when the forcing says so, to the translational rows.
pub(super) fn thesis_rhs(
    c: &AttitudeCoefficients,
    p: &VehicleParams,
    x: &ThesisState,
    u: [f64; 4],
    wr: f64,
    attitude_only: bool,
    forcing: Option<&Forcing>,
) -> ThesisState {
    let (roll, pitch, yaw) = (x[0], x[2], x[4]);
    let mut torques = [u[1], u[2], u[3]];
    if let Some(f) = forcing {
        for (t, push) in torques.iter_mut().zip(f.torque_nm.iter()) {
            *t += push;
        }
    }
    let acc = c.angular_acceleration([x[1], x[3], x[5]], torques, wr);
    let mut dx = ThesisState::zeros();
    dx[0] = x[1];
    dx[1] = acc[0];
    dx[2] = x[3];
    dx[3] = acc[1];
    dx[4] = x[5];
    dx[5] = acc[2];
    if !attitude_only {
        let (sr, cr) = roll.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sy, cy) = yaw.sin_cos();
        let a = u[0] / p.mass_kg;
        dx[6] = x[7];
        dx[7] = a * (cr * sp * cy + sr * sy);
        dx[8] = x[9];
        dx[9] = a * (cr * sp * sy - sr * cy);
        // docs/thesis.md, 'Corrections': the z row integrates ż (x12), not ẋ (x8) as printed.
        dx[10] = x[11];
        dx[11] = a * cr * cp - p.gravity_m_s2;
        if let Some(f) = forcing {
            let mut force = f.force_n;
            if f.drag {
                force += drag_force(p, Vector3::new(x[7], x[9], x[11]) - f.wind_m_s);
            }
            dx[7] += force.x / p.mass_kg;
            dx[9] += force.y / p.mass_kg;
            dx[11] += force.z / p.mass_kg;
        }
    }
    dx
}

/// Rigid body with body rates, T matrix, gyroscopic term, drag on the
/// air-relative velocity and rotor lag; a push's force acts in the world
/// frame, its torque in the body frame.
pub(super) fn full_rhs(
    p: &VehicleParams,
    mixer: &Mixer,
    x: &FullState,
    rotor_cmd: [f64; 4],
    attitude_only: bool,
    forcing: Option<&Forcing>,
) -> FullState {
    let lag = p.rotor_time_constant_s;
    let rpm = if lag > 0.0 {
        [x[12], x[13], x[14], x[15]]
    } else {
        rotor_cmd
    };
    let u = mixer.wrench(rpm);
    let euler = [x[6], x[7], x[8]];
    let w = Vector3::new(x[9], x[10], x[11]);
    let eta_dot = euler_rate_matrix(euler[0], euler[1]) * w;
    let w_dot = RigidBody::new(p).body_rate_derivative(
        &w,
        &eta_dot,
        &Vector3::new(u[1], u[2], u[3]),
        Mixer::relative_speed_rad_s(rpm),
        forcing.map(|f| &f.torque_nm),
    );

    let mut dx = FullState::zeros();
    if !attitude_only {
        let v = Vector3::new(x[3], x[4], x[5]);
        let thrust = rotation(euler) * Vector3::new(0.0, 0.0, u[0]);
        let v_air = forcing.map_or(v, |f| v - f.wind_m_s);
        let mut force = thrust + drag_force(p, v_air);
        if let Some(f) = forcing {
            force += f.force_n;
        }
        let acc = force / p.mass_kg - Vector3::new(0.0, 0.0, p.gravity_m_s2);
        dx.fixed_rows_mut::<3>(0).copy_from(&v);
        dx.fixed_rows_mut::<3>(3).copy_from(&acc);
    }
    dx.fixed_rows_mut::<3>(6).copy_from(&eta_dot);
    dx.fixed_rows_mut::<3>(9).copy_from(&w_dot);
    if lag > 0.0 {
        for i in 0..4 {
            dx[12 + i] = (rotor_cmd[i] - x[12 + i]) / lag;
        }
    }
    dx
}
