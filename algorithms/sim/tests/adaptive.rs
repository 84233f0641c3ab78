//! The adaptive FBL+LMPC in-process: on the nominal vehicle it flies the
//! attitude step and the circle as FBL+LMPC does, and on a vehicle heavier
//! than the controllers think (`[mismatch]`) its estimate converges to the
//! plant's mass and inertia and it tracks at least as well as FBL+LMPC.

use quadmpc_sim::{FlightMetrics, FlightResult, fly};
use shared_types::ControllerKind;
use shared_types::outputs::{AttitudeMetrics, TrackingMetrics};
use shared_types::scenario::Scenario;

/// The thesis's settings (vehicle, plant, truth estimator, controllers,
/// position loop, reference) with `rest` for the experiments.
fn thesis_with(rest: &str) -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/thesis.toml");
    let thesis = std::fs::read_to_string(path).unwrap();
    let settings = &thesis[..thesis.find("[[experiments]]").unwrap()];
    Scenario::parse(&format!("{settings}\n{rest}")).unwrap()
}

const CONTROLLERS: &str = r#"controllers = ["fbl-lmpc", "adaptive-fbl-lmpc"]"#;

/// The vehicle the plant flies: 30 % heavier, inertias off by −20 % to +40 %.
const MISMATCH: &str = r#"
[mismatch]
mass_scale = 1.3
inertia_scale = [1.25, 0.8, 1.4]
"#;

/// The same, and a 0.4 kg payload picked up at 25 s.
const PAYLOAD: &str = r#"
payloads = [{ at_s = 25.0, mass_kg = 0.4 }]
"#;

/// FBL+LMPC's and the adaptive controller's flights of `experiments`.
fn both(scenario: &Scenario) -> [FlightResult; 2] {
    let flights = scenario.flights();
    assert_eq!(flights.len(), 2);
    let r: Vec<FlightResult> = flights.iter().map(|p| fly(p, None).unwrap()).collect();
    for r in &r {
        assert!(r.divergence.is_none(), "{}: {:?}", r.flight, r.divergence);
    }
    assert_eq!(r[1].controller, ControllerKind::AdaptiveFblLmpc);
    r.try_into().expect("two flights")
}

fn tracking(r: &FlightResult) -> &TrackingMetrics {
    match &r.metrics {
        FlightMetrics::Tracking(m) => m,
        FlightMetrics::Attitude(_) => panic!("{} is an attitude test", r.flight),
    }
}

fn attitude(r: &FlightResult) -> &AttitudeMetrics {
    match &r.metrics {
        FlightMetrics::Attitude(m) => m,
        FlightMetrics::Tracking(_) => panic!("{} is a tracking flight", r.flight),
    }
}

/// Horizontal RMSE, m.
fn xy_rmse(m: &TrackingMetrics) -> f64 {
    m.rmse_m.x.hypot(m.rmse_m.y)
}

fn circle(mismatch: &str) -> Scenario {
    thesis_with(&format!(
        "{mismatch}\n[[experiments]]\nname = \"circle\"\nkind = \"tracking\"\n\
         trajectories = [\"circle\"]\n{CONTROLLERS}\n"
    ))
}

fn step(mismatch: &str) -> Scenario {
    thesis_with(&format!(
        "{mismatch}\n[[experiments]]\nname = \"step\"\nkind = \"attitude\"\n\
         tests = [\"step\"]\n{CONTROLLERS}\n"
    ))
}

#[test]
fn on_the_nominal_vehicle_it_flies_the_step_and_the_circle_as_fbl_lmpc() {
    let [fbl, adaptive] = both(&step(""));
    let (f, a) = (attitude(&fbl), attitude(&adaptive));
    eprintln!("nominal step: fbl {f:?}\nadaptive {a:?}");
    for (fs, as_) in [
        (f.settling_s.roll, a.settling_s.roll),
        (f.settling_s.pitch, a.settling_s.pitch),
        (f.settling_s.yaw, a.settling_s.yaw),
    ] {
        let (fs, as_) = (fs.unwrap(), as_.expect("the adaptive step settles"));
        assert!(as_ <= fs * 1.1 + 0.02, "settling {as_} s vs {fs} s");
    }
    let [fbl, adaptive] = both(&circle(""));
    let (f, a) = (xy_rmse(tracking(&fbl)), xy_rmse(tracking(&adaptive)));
    eprintln!("nominal circle: xy RMSE fbl {f} m, adaptive {a} m");
    assert!(a <= f * 1.05, "adaptive {a} m vs fbl {f} m");
    let last = adaptive.telemetry.last().unwrap();
    assert!(
        (last.mass_estimate_kg / 1.587 - 1.0).abs() < 0.02,
        "{last:?}"
    );
}

#[test]
fn on_a_heavier_vehicle_its_estimate_converges_and_it_tracks_at_least_as_well() {
    let scenario = circle(&format!("{MISMATCH}{PAYLOAD}"));
    let plan = &scenario.flights()[0];
    let truth = plan.mismatch.vehicle_at(&plan.vehicle, plan.duration_s);
    let [fbl, adaptive] = both(&scenario);
    let last = adaptive.telemetry.last().unwrap();
    let mass_error = last.mass_estimate_kg / truth.mass_kg - 1.0;
    let inertia = [
        last.inertia_estimate_xx_kg_m2,
        last.inertia_estimate_yy_kg_m2,
        last.inertia_estimate_zz_kg_m2,
    ];
    let inertia_error: Vec<f64> = (0..3)
        .map(|i| inertia[i] / truth.inertia_kg_m2[i] - 1.0)
        .collect();
    let (f, a) = (tracking(&fbl), tracking(&adaptive));
    eprintln!(
        "mismatched circle: mass error {mass_error:+.4}, inertia errors {inertia_error:+.4?}\n\
         xy RMSE fbl {} m, adaptive {} m; z RMSE fbl {} m, adaptive {} m",
        xy_rmse(f),
        xy_rmse(a),
        f.rmse_m.z,
        a.rmse_m.z
    );
    assert!(mass_error.abs() < 0.02, "{mass_error}");
    // The circle hardly tilts: the horizontal errors are the same to 0.1 %.
    assert!(
        xy_rmse(a) <= xy_rmse(f) * 1.001,
        "{} vs {}",
        xy_rmse(a),
        xy_rmse(f)
    );
    assert!(a.rmse_m.z <= f.rmse_m.z, "{} vs {}", a.rmse_m.z, f.rmse_m.z);
}

#[test]
fn on_a_mismatched_vehicle_the_attitude_step_teaches_the_inertia() {
    let scenario = step(MISMATCH);
    let truth = scenario.flights()[0].plant_vehicle();
    let [fbl, adaptive] = both(&scenario);
    let last = adaptive.telemetry.last().unwrap();
    let inertia = [
        last.inertia_estimate_xx_kg_m2,
        last.inertia_estimate_yy_kg_m2,
        last.inertia_estimate_zz_kg_m2,
    ];
    let errors: Vec<f64> = (0..3)
        .map(|i| inertia[i] / truth.inertia_kg_m2[i] - 1.0)
        .collect();
    let (f, a) = (attitude(&fbl), attitude(&adaptive));
    eprintln!(
        "mismatched step: inertia errors {errors:+.4?}\nfbl overshoot {:?} settling {:?} rmse {:?}\n\
         adaptive overshoot {:?} settling {:?} rmse {:?}",
        f.overshoot_pct, f.settling_s, f.rmse_rad, a.overshoot_pct, a.settling_s, a.rmse_rad
    );
    for e in &errors {
        assert!(e.abs() < 0.05, "{errors:?}");
    }
    assert_eq!(
        last.mass_estimate_kg, 1.587,
        "an attitude test teaches no mass"
    );
}
