//! One solve of each attitude controller at the thesis's attitude settings
//! (Ts 0.1 s, Np 20, Nc 3) and the tracking settings (Ts 0.01 s, Np 30,
//! NMPC Np 20, Nc 6), cold and warm, each with the torque boxes and with
//! `rotor_limits = "coupled"` (`-rotors`), and the FBL map
//! (docs/performance.md).
//!
//! - cold: the first step of a freshly built controller (building is not
//!   timed): no previous estimate, no plan to warm-start from;
//! - warm: steps of a running controller, replaying the estimates of a 1 rad
//!   step on all axes flown by the same controller (transient included).
//!
//! `cargo bench -p quadmpc-control --bench controllers`

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use quadmpc_control::fbl::fbl_torques;
use quadmpc_control::{AttitudeController, build};
use quadmpc_model::AttitudeCoefficients;
use shared_types::scenario::{
    FallbackSettings, FblInputLimits, MpcSettings, NmpcMode, RotorLimits,
};
use shared_types::{ControllerKind, Stamp, VehicleParams, VehicleState};
use std::hint::black_box;
use std::time::Duration;

fn variants() -> Vec<(String, ControllerKind, MpcSettings)> {
    let mut out = Vec::new();
    for (name, ts, np, np_nmpc, nc) in [("thesis", 0.1, 20, 20, 3), ("tracking", 0.01, 30, 20, 6)] {
        let base = |kind| MpcSettings {
            ts_s: ts,
            np: if kind == ControllerKind::Nmpc {
                np_nmpc
            } else {
                np
            },
            nc,
            ..MpcSettings::default()
        };
        out.push((
            format!("lmpc/{name}"),
            ControllerKind::Lmpc,
            base(ControllerKind::Lmpc),
        ));
        out.push((
            format!("fbl-lmpc-clip/{name}"),
            ControllerKind::FblLmpc,
            base(ControllerKind::FblLmpc),
        ));
        let mut s = base(ControllerKind::FblLmpc);
        s.input_limits = FblInputLimits::StateDependent;
        out.push((
            format!("fbl-lmpc-state-dependent/{name}"),
            ControllerKind::FblLmpc,
            s,
        ));
        out.push((
            format!("nmpc-rti/{name}"),
            ControllerKind::Nmpc,
            base(ControllerKind::Nmpc),
        ));
        let mut s = base(ControllerKind::Nmpc);
        s.mode = NmpcMode::Converged;
        out.push((format!("nmpc-converged/{name}"), ControllerKind::Nmpc, s));
    }
    // Each with rotor_limits = "coupled": one QP over the three axes.
    let coupled: Vec<_> = out
        .iter()
        .filter(|(label, ..)| !label.starts_with("fbl-lmpc-clip"))
        .map(|(label, kind, s)| {
            let (head, settings) = label.split_once('/').expect("name/settings");
            let s = MpcSettings {
                rotor_limits: RotorLimits::Coupled,
                ..s.clone()
            };
            (format!("{head}-rotors/{settings}"), *kind, s)
        })
        .collect();
    out.extend(coupled);
    out
}

fn make(kind: ControllerKind, s: &MpcSettings, v: &VehicleParams) -> Box<dyn AttitudeController> {
    build(kind, s, &FallbackSettings::default(), v).expect("valid settings")
}

fn solves(c: &mut Criterion) {
    let v = VehicleParams::default();
    let mut group = c.benchmark_group("attitude");
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    for (label, kind, s) in variants() {
        let flight = common::fly(
            make(kind, &s, &v).as_mut(),
            &v,
            s.ts_s,
            2.0,
            &VehicleState::default(),
            |_| [1.0; 3],
        );
        let (first_cmd, first_est) = (flight.commands[0], flight.estimates[0]);
        group.bench_function(format!("{label}/cold"), |b| {
            b.iter_batched(
                || make(kind, &s, &v),
                |mut ctrl| black_box(ctrl.step(&first_cmd, &first_est)),
                BatchSize::PerIteration,
            )
        });
        group.bench_function(format!("{label}/warm"), |b| {
            let mut ctrl = make(kind, &s, &v);
            let n = flight.estimates.len();
            let mut k = 0usize;
            b.iter(|| {
                let mut est = flight.estimates[k % n];
                est.stamp = Stamp::new(k as u64, est.stamp.sim_time_s);
                let out = ctrl.step(&flight.commands[k % n], &est);
                k += 1;
                black_box(out)
            })
        });
    }
    group.finish();
}

fn fbl_map(c: &mut Criterion) {
    let coeffs = AttitudeCoefficients::new(&VehicleParams::default());
    c.bench_function("fbl-map", |b| {
        b.iter(|| {
            fbl_torques(
                &coeffs,
                black_box([3.0, -2.0, 1.0]),
                black_box([1.5, -2.5, 4.0]),
            )
        })
    });
}

criterion_group!(benches, solves, fbl_map);
criterion_main!(benches);
