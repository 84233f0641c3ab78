//! The estimator against a plant built with other parameters than the
//! nominal ones it starts from, flown by a fixed PD on the nominal model.

use super::*;
use crate::Estimator;
use quadmpc_model::{Plant, Sensors};
use shared_types::VehicleState;
use shared_types::scenario::{EstimatorMode, EstimatorSettings, PlantModel, SensorSettings};

const TS: f64 = 0.01;

/// Attitude references of the excitation: sines of a few degrees on each
/// axis, 4–6 rad/s² at their peaks (0 for a hover).
fn reference(t: f64, excite: bool) -> [f64; 3] {
    let a = if excite { 1.0 } else { 0.0 };
    [
        a * 0.15 * (2.0 * std::f64::consts::PI * 1.0 * t).sin(),
        a * 0.15 * (2.0 * std::f64::consts::PI * 0.9 * t + 1.0).sin(),
        a * 0.3 * (2.0 * std::f64::consts::PI * 0.6 * t).sin(),
    ]
}

/// A fixed controller on the nominal model: PD on each angle and on the
/// altitude around 3 m (no integral: a heavier vehicle just hangs lower).
fn pd(nominal: &VehicleParams, est: &StateEstimate, reference: [f64; 3]) -> [f64; 4] {
    let (kp, kd) = (100.0, 20.0);
    let tilt = est.attitude[0].cos() * est.attitude[1].cos();
    let z_accel = 4.0 * (3.0 - est.position[2]) - 3.0 * est.velocity[2];
    let mut u = [
        nominal.mass_kg * (nominal.gravity_m_s2 + z_accel) / tilt,
        0.0,
        0.0,
        0.0,
    ];
    for i in 0..3 {
        let accel = kp * (reference[i] - est.attitude[i]) - kd * est.euler_rates[i];
        u[1 + i] = nominal.inertia_kg_m2[i] * accel;
    }
    u
}

/// A flight at 3 m, its plant made of `truth(t)` (rebuilt from the current
/// state when that changes); the last estimate and all of them.
struct Flight {
    nominal: VehicleParams,
    mode: EstimatorMode,
    sensors: SensorSettings,
}

impl Flight {
    fn new(mode: EstimatorMode) -> Self {
        Self {
            nominal: VehicleParams::default(),
            mode,
            sensors: SensorSettings::default(),
        }
    }

    fn fly(
        &self,
        seconds: f64,
        excite: bool,
        truth: impl Fn(f64) -> VehicleParams,
    ) -> Vec<ParameterEstimate> {
        let settings = EstimatorSettings {
            mode: self.mode,
            ..Default::default()
        };
        let mut estimator =
            Estimator::new(&settings, &self.sensors, &self.nominal, TS, 0.0).unwrap();
        let mut parameters =
            ParameterEstimator::new(&settings.parameters, &self.nominal, TS).unwrap();
        let mut sensors = Sensors::new(&self.sensors, 0.0, 3);
        let hover = VehicleState {
            position: [0.0, 0.0, 3.0],
            rotor_rpm: [self.nominal.hover_rpm(); 4],
            ..Default::default()
        };
        let mut params = truth(0.0);
        let mut plant = Plant::new(PlantModel::Thesis, &params, 0.001, false).with_state(&hover);
        let (mut applied, mut out) = (plant.applied(), Vec::new());
        for tick in 0..(seconds / TS) as u64 {
            let t = tick as f64 * TS;
            if truth(t) != params {
                params = truth(t);
                plant = Plant::new(PlantModel::Thesis, &params, 0.001, false)
                    .with_state(&plant.state());
            }
            let reading = sensors.measure(tick, t, &plant.state(), applied);
            let est = estimator.step(&reading);
            out.push(parameters.step(&reading, &est));
            applied = plant.advance(pd(&self.nominal, &est, reference(t, excite)), TS);
        }
        out
    }
}

/// A vehicle 30 % heavier than nominal, its inertias off by −20 % to +40 %.
fn other(nominal: &VehicleParams) -> VehicleParams {
    let scale = [1.25, 0.8, 1.4];
    VehicleParams {
        mass_kg: 1.3 * nominal.mass_kg,
        inertia_kg_m2: [0, 1, 2].map(|i| scale[i] * nominal.inertia_kg_m2[i]),
        ..nominal.clone()
    }
}

fn relative_error(estimate: f64, truth: f64) -> f64 {
    (estimate / truth - 1.0).abs()
}

#[test]
fn an_excited_flight_converges_to_the_true_mass_and_inertia_of_another_vehicle() {
    for (mode, noise) in [(EstimatorMode::Truth, 0.0), (EstimatorMode::Kalman, 1.0)] {
        let mut flight = Flight::new(mode);
        flight.sensors = SensorSettings {
            attitude_sigma_rad: 0.002 * noise,
            body_rate_sigma_rad_s: 0.005 * noise,
            position_sigma_m: 0.005 * noise,
            ..SensorSettings::default()
        };
        let truth = other(&flight.nominal);
        let run = flight.fly(20.0, true, |_| truth.clone());
        let last = run.last().unwrap();
        let what = format!("{mode:?}: {last:?}");
        assert!(relative_error(last.mass_kg, truth.mass_kg) < 0.03, "{what}");
        for i in 0..3 {
            let e = relative_error(last.inertia_kg_m2[i], truth.inertia_kg_m2[i]);
            assert!(e < 0.05, "axis {i}, {what}");
            assert!(last.updates[1 + i] > 100, "{what}");
        }
    }
}

#[test]
fn a_hover_teaches_the_mass_but_leaves_the_inertia_nominal() {
    let flight = Flight::new(EstimatorMode::Truth);
    let truth = other(&flight.nominal);
    let run = flight.fly(10.0, false, |_| truth.clone());
    let last = run.last().unwrap();
    assert!(
        relative_error(last.mass_kg, truth.mass_kg) < 0.03,
        "{last:?}"
    );
    assert_eq!(last.inertia_kg_m2, flight.nominal.inertia_kg_m2, "{last:?}");
    assert_eq!(&last.updates[1..], &[0, 0, 0]);
}

#[test]
fn the_mass_estimate_follows_a_payload_picked_up_in_flight() {
    let flight = Flight::new(EstimatorMode::Truth);
    let nominal = flight.nominal.clone();
    let heavier = |t: f64| VehicleParams {
        mass_kg: nominal.mass_kg * if t < 10.0 { 1.0 } else { 1.4 },
        ..nominal.clone()
    };
    let run = flight.fly(20.0, true, heavier);
    let at = |t: f64| run[(t / TS) as usize].mass_kg;
    assert!(
        relative_error(at(9.9), nominal.mass_kg) < 0.03,
        "{}",
        at(9.9)
    );
    assert!(
        relative_error(at(19.9), 1.4 * nominal.mass_kg) < 0.03,
        "{}",
        at(19.9)
    );
}

#[test]
fn the_estimates_stay_within_their_bounds() {
    let flight = Flight::new(EstimatorMode::Truth);
    let nominal = flight.nominal.clone();
    let far = VehicleParams {
        mass_kg: 4.0 * nominal.mass_kg,
        inertia_kg_m2: nominal.inertia_kg_m2.map(|i| i / 4.0),
        ..nominal.clone()
    };
    let run = flight.fly(5.0, true, |_| far.clone());
    let [lo, hi] = ParameterEstimatorSettings::default().bounds;
    for p in &run {
        assert!(p.mass_kg <= hi * nominal.mass_kg * (1.0 + 1e-12), "{p:?}");
        for i in 0..3 {
            assert!(p.inertia_kg_m2[i] >= lo * nominal.inertia_kg_m2[i] * (1.0 - 1e-12));
        }
    }
}
