//! `rotor_limits = "coupled"`: what the MPCs command, the four rotors can
//! deliver (docs/controllers.md, 'Coupled rotor limits').

mod common;

use common::{Trace, fly};
use quadmpc_control::{AttitudeController, build};
use quadmpc_model::Mixer;
use shared_types::scenario::{FallbackSettings, FblInputLimits, MpcSettings, RotorLimits};
use shared_types::{ControllerKind, VehicleParams, VehicleState};

/// The attitude-step test at the thesis's attitude settings (Ts 0.1 s,
/// Np 20, Nc 3, the same for the three controllers): the combined 1 rad
/// step asks for more roll, pitch and yaw torque at once than the rotors
/// have.
fn settings(rotor_limits: RotorLimits) -> MpcSettings {
    MpcSettings {
        ts_s: 0.1,
        np: 20,
        nc: 3,
        rotor_limits,
        // FBL+LMPC bounds v through its map for either kind of limit.
        input_limits: FblInputLimits::StateDependent,
        ..MpcSettings::default()
    }
}

const KINDS: [ControllerKind; 3] = [
    ControllerKind::Lmpc,
    ControllerKind::FblLmpc,
    ControllerKind::Nmpc,
];

fn flight(kind: ControllerKind, rotor_limits: RotorLimits, step_rad: f64) -> Trace {
    let v = VehicleParams::default();
    let s = settings(rotor_limits);
    let mut c: Box<dyn AttitudeController> =
        build(kind, &s, &FallbackSettings::default(), &v).expect("valid settings");
    fly(
        c.as_mut(),
        &v,
        s.ts_s,
        4.0,
        &VehicleState::default(),
        |_| [step_rad; 3],
    )
}

/// Over a flight: the largest gap between the torques commanded and those
/// the mixer delivers, relative to the commanded torques' size, and for
/// each torque the smallest share of it that arrives while it is large
/// (≥ 10 % of its limit).
fn delivery(tr: &Trace) -> (f64, [f64; 3]) {
    let v = VehicleParams::default();
    let mixer = Mixer::new(&v);
    let limits = v.torque_limits_nm();
    let (mut gap, mut share) = (0.0_f64, [1.0_f64; 3]);
    for u in &tr.commanded {
        let got = mixer.saturate(*u);
        let size = u[1..].iter().fold(1e-9_f64, |m, t| m.max(t.abs()));
        for i in 1..4 {
            gap = gap.max((got[i] - u[i]).abs() / size);
            if u[i].abs() >= 0.1 * limits[i - 1] {
                share[i - 1] = share[i - 1].min(got[i] / u[i]);
            }
        }
    }
    (gap, share)
}

#[test]
fn with_coupled_limits_every_commanded_torque_is_delivered() {
    for kind in KINDS {
        let (gap, share) = delivery(&flight(kind, RotorLimits::Coupled, 1.0));
        assert!(
            gap <= 1e-6,
            "{kind}: delivered torque off by {gap} relative"
        );
        assert!(
            share.iter().all(|s| *s >= 1.0 - 1e-6),
            "{kind}: only {share:?} of the torques arrive"
        );
    }
}

#[test]
fn with_boxes_the_rotors_cannot_deliver_the_combined_step() {
    for kind in KINDS {
        let (gap, share) = delivery(&flight(kind, RotorLimits::Boxes, 1.0));
        eprintln!("{kind} with boxes: at worst {share:.3?} of U2, U3, U4 arrive");
        let worst = share.iter().fold(1.0_f64, |m, s| m.min(*s));
        // A rotor clamps at 0 rpm: a visible share of a torque is lost.
        assert!(
            gap > 1e-2 && worst < 0.99,
            "{kind}: gap {gap}, shares {share:?}"
        );
    }
}

#[test]
fn coupled_limits_change_nothing_when_no_rotor_limit_is_met() {
    for kind in KINDS {
        let coupled = flight(kind, RotorLimits::Coupled, 0.05);
        let boxes = flight(kind, RotorLimits::Boxes, 0.05);
        // Every rotor stays clear of 0 rpm and of its maximum.
        let v = VehicleParams::default();
        let mixer = Mixer::new(&v);
        for u in &boxes.commanded {
            for rpm in mixer.rotor_speeds(*u) {
                assert!(
                    rpm > 100.0 && rpm < v.max_rotor_rpm - 100.0,
                    "{kind}: {rpm}"
                );
            }
        }
        for (k, (a, b)) in coupled.commanded.iter().zip(&boxes.commanded).enumerate() {
            for i in 1..4 {
                assert!(
                    (a[i] - b[i]).abs() <= 1e-9,
                    "{kind}: step {k}, U{} {} vs {}",
                    i + 1,
                    a[i],
                    b[i]
                );
            }
        }
    }
}
