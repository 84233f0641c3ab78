//! Attitude-only experiments (thesis Tables 5.1–5.5; docs/thesis.md,
//! 'Experiment matrix'): simultaneous
//! 1 rad steps and 1 rad / 1 rad/s sines on roll, pitch and yaw for each
//! controller, at the thesis's attitude settings and at the tracking
//! settings, on the thesis plant with the true state fed back.
//!
//! `cargo run --release -p quadmpc-control --example attitude_tables`

#[path = "../tests/common/mod.rs"]
mod common;

use common::{effort, fly, overshoot_pct, percentile, rmse, settling_s};
use quadmpc_control::build;
use shared_types::scenario::{
    FallbackSettings, FblInputLimits, FblWeightUnits, MpcSettings, NmpcMode,
};
use shared_types::{ControllerKind, VehicleParams, VehicleState, thesis};

struct Variant {
    label: &'static str,
    kind: ControllerKind,
    tweak: fn(&mut MpcSettings),
    /// Only at the tracking settings (horizon comparisons).
    tracking_only: bool,
}

fn main() {
    let vehicle = VehicleParams::default();
    let variants = [
        Variant {
            label: "LMPC",
            kind: ControllerKind::Lmpc,
            tweak: |_| {},
            tracking_only: false,
        },
        Variant {
            label: "FBL+LMPC",
            kind: ControllerKind::FblLmpc,
            tweak: |_| {},
            tracking_only: false,
        },
        Variant {
            label: "FBL+LMPC state-dep.",
            kind: ControllerKind::FblLmpc,
            tweak: |s| s.input_limits = FblInputLimits::StateDependent,
            tracking_only: false,
        },
        Variant {
            label: "FBL+LMPC r on Δv",
            kind: ControllerKind::FblLmpc,
            tweak: |s| s.fbl_r_units = FblWeightUnits::Virtual,
            tracking_only: false,
        },
        Variant {
            label: "NMPC rti",
            kind: ControllerKind::Nmpc,
            tweak: |_| {},
            tracking_only: false,
        },
        Variant {
            label: "NMPC converged",
            kind: ControllerKind::Nmpc,
            tweak: |s| s.mode = NmpcMode::Converged,
            tracking_only: false,
        },
        // The same horizon for both, to tell the model from the horizon.
        Variant {
            label: "LMPC Np 20",
            kind: ControllerKind::Lmpc,
            tweak: |s| s.np = 20,
            tracking_only: true,
        },
        Variant {
            label: "NMPC rti Np 30",
            kind: ControllerKind::Nmpc,
            tweak: |s| s.np = 30,
            tracking_only: true,
        },
    ];
    let settings = [
        (
            "thesis attitude settings: Ts 0.1 s, Np 20, Nc 3",
            0.1,
            20,
            20,
            3,
        ),
        (
            "tracking settings: Ts 0.01 s, Np 30 (NMPC 20), Nc 6",
            0.01,
            30,
            20,
            6,
        ),
    ];
    for (title, ts, np, np_nmpc, nc) in settings {
        println!("\n## {title}\n");
        for test in ["step", "sine"] {
            println!("### {test}\n");
            println!(
                "| controller | overshoot % r/p/y | settling s r/p/y | RMSE rad r/p/y | ∫|U|dt U2/U3/U4 | ∫U²dt U2/U3/U4 | |∫U dt| U2/U3/U4 | solve µs median/p99/max | iter median |"
            );
            println!("|---|---|---|---|---|---|---|---|---|");
            for v in variants.iter().filter(|v| ts < 0.05 || !v.tracking_only) {
                let mut s = MpcSettings {
                    ts_s: ts,
                    np: if v.kind == ControllerKind::Nmpc {
                        np_nmpc
                    } else {
                        np
                    },
                    nc,
                    ..MpcSettings::default()
                };
                (v.tweak)(&mut s);
                let mut ctrl = build(v.kind, &s, &FallbackSettings::default(), &vehicle)
                    .expect("valid settings");
                let reference = move |t: f64| match test {
                    "step" => [1.0; 3],
                    _ => [t.sin(); 3],
                };
                let tr = fly(
                    ctrl.as_mut(),
                    &vehicle,
                    ts,
                    10.0,
                    &VehicleState::default(),
                    reference,
                );
                let f3 = |f: &dyn Fn(usize) -> String| format!("{} / {} / {}", f(0), f(1), f(2));
                let (os, st) = if test == "step" {
                    (
                        f3(&|a| format!("{:.1}", overshoot_pct(&tr, a, 1.0))),
                        f3(&|a| {
                            settling_s(&tr, a, 1.0).map_or("—".into(), |t| format!("{t:.2}"))
                        }),
                    )
                } else {
                    ("".into(), "".into())
                };
                let mut iters: Vec<f64> = tr.iterations.iter().map(|&i| f64::from(i)).collect();
                iters.sort_by(f64::total_cmp);
                println!(
                    "| {} | {} | {} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} | {:.0} |",
                    v.label,
                    os,
                    st,
                    f3(&|a| format!("{:.3}", rmse(&tr, a))),
                    f3(&|a| format!("{:.3}", effort(&tr, a + 1).0)),
                    f3(&|a| format!("{:.4}", effort(&tr, a + 1).1)),
                    f3(&|a| format!("{:.2e}", effort(&tr, a + 1).2)),
                    percentile(&tr.solve_us, 50.0),
                    percentile(&tr.solve_us, 99.0),
                    percentile(&tr.solve_us, 100.0),
                    percentile(&iters, 50.0),
                );
            }
            if ts == thesis::ATTITUDE_SETTINGS.ts_s {
                print_thesis_rows(test);
            }
            println!();
        }
    }
}

/// The thesis's Tables 5.1–5.5 in the same columns (its effort is the
/// signed |∫U dt| only).
fn print_thesis_rows(test: &str) {
    for kind in ControllerKind::THESIS {
        let (os, st) = match (test, thesis::step_transient(kind)) {
            ("step", Some(t)) => (
                format!(
                    "{} / {} / {}",
                    t.overshoot_pct.roll, t.overshoot_pct.pitch, t.overshoot_pct.yaw
                ),
                format!(
                    "{} / {} / {}",
                    t.settling_s.roll, t.settling_s.pitch, t.settling_s.yaw
                ),
            ),
            _ => (String::new(), String::new()),
        };
        let effort = thesis::attitude_effort_signed(test, kind).map_or(String::new(), |e| {
            format!("{:.3e} / {:.3e} / {:.3e}", e.u2, e.u3, e.u4)
        });
        println!(
            "| thesis {} | {os} | {st} | | | | {effort} | | |",
            kind.label()
        );
    }
}
