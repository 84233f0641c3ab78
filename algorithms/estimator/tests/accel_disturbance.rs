//! The estimator's disturbance acceleration against a known external force
//! on a simulated vehicle. The force is added to the plant's translation by
//! the test: the thesis plant's translation does not act back on its
//! attitude, so adding F/m over each sample is exact.

use quadmpc_estimator::Estimator;
use quadmpc_model::{Plant, Sensors};
use shared_types::scenario::{EstimatorMode, EstimatorSettings, PlantModel, SensorSettings};
use shared_types::{VehicleParams, VehicleState};

const TS: f64 = 0.01;
/// The external force, N (world frame), acting from `FORCE_AT_S`.
const FORCE_N: [f64; 3] = [0.4, -0.3, -0.8];
const FORCE_AT_S: f64 = 1.0;

/// What the flight is: hovering at 50 m at hover thrust under the force,
/// or at rest on the ground with the rotors stopped and no force.
#[derive(Clone, Copy, PartialEq)]
enum Flight {
    Pushed,
    Grounded,
}

/// One reading's estimate.
struct Sample {
    t: f64,
    /// The estimated disturbance, m/s².
    d: [f64; 3],
    /// The velocity estimate's largest error on any axis, m/s.
    velocity_err: f64,
}

/// The estimate after each reading.
fn fly(
    settings: &EstimatorSettings,
    sensors: &SensorSettings,
    flight: Flight,
    duration_s: f64,
) -> Vec<Sample> {
    let v = VehicleParams::default();
    let mut est = Estimator::new(settings, sensors, &v, TS, 0.0).unwrap();
    let mut plant = Plant::new(PlantModel::Thesis, &v, 0.001, false);
    let mut thrust = 0.0;
    if flight == Flight::Pushed {
        thrust = v.weight_n();
        plant = plant.with_state(&VehicleState {
            position: [0.0, 0.0, 50.0],
            rotor_rpm: [v.hover_rpm(); 4],
            ..Default::default()
        });
    }
    let mut sensors = Sensors::new(sensors, 0.0, 3);
    let mut applied = [thrust, 0.0, 0.0, 0.0];
    let mut out = Vec::new();
    for k in 0..(duration_s / TS).round() as u64 {
        let t = k as f64 * TS;
        let truth = plant.state();
        let e = est.step(&sensors.measure(k, t, &truth, applied));
        assert_eq!(e.accel_disturbance, est.accel_disturbance());
        let velocity_err = (0..3)
            .map(|i| (e.velocity[i] - truth.velocity[i]).abs())
            .fold(0.0, f64::max);
        out.push(Sample {
            t,
            d: e.accel_disturbance,
            velocity_err,
        });
        applied = plant.advance([thrust, 0.0, 0.0, 0.0], TS);
        if flight == Flight::Pushed && t >= FORCE_AT_S - 1e-9 {
            let mut s = plant.state();
            for (i, a) in expected().into_iter().enumerate() {
                s.position[i] += 0.5 * a * TS * TS;
                s.velocity[i] += a * TS;
            }
            plant = plant.with_state(&s);
        }
    }
    out
}

fn with_disturbance(mode: EstimatorMode) -> EstimatorSettings {
    EstimatorSettings {
        mode,
        accel_disturbance_state: true,
        ..Default::default()
    }
}

fn noisy() -> SensorSettings {
    SensorSettings {
        attitude_sigma_rad: 0.02,
        body_rate_sigma_rad_s: 0.05,
        position_sigma_m: 0.02,
        seed: 1,
    }
}

/// F/m per axis, m/s².
fn expected() -> [f64; 3] {
    FORCE_N.map(|f| f / VehicleParams::default().mass_kg)
}

/// Every estimate from `after_s` past the force's onset is within
/// `relative` of F/m on each axis.
fn assert_converged(run: &[Sample], after_s: f64, relative: f64) {
    let want = expected();
    for Sample { t, d, .. } in run.iter().filter(|x| x.t >= FORCE_AT_S + after_s) {
        for i in 0..3 {
            let err = (d[i] - want[i]).abs() / want[i].abs();
            assert!(err < relative, "t {t:.2} axis {i}: {} vs {}", d[i], want[i]);
        }
    }
}

#[test]
fn the_kalman_state_finds_a_constant_force_within_two_seconds() {
    // Noise-free sensors: the filter's own transient, to 2 % in 2 s.
    let s = SensorSettings::default();
    let run = fly(
        &with_disturbance(EstimatorMode::Kalman),
        &s,
        Flight::Pushed,
        8.0,
    );
    assert_converged(&run, 2.0, 0.02);
    // Before the force there is nothing to find.
    assert!(
        run.iter()
            .filter(|x| x.t <= FORCE_AT_S)
            .all(|x| x.d == [0.0; 3])
    );
    // Noisy sensors (2 cm on the position): the mean over the last 5 s
    // within 0.05 m/s², the scatter below 0.15 m/s² rms.
    let run = fly(
        &with_disturbance(EstimatorMode::Kalman),
        &noisy(),
        Flight::Pushed,
        8.0,
    );
    let late: Vec<&[f64; 3]> = run.iter().filter(|x| x.t >= 3.0).map(|x| &x.d).collect();
    let n = late.len() as f64;
    for (i, want) in expected().iter().enumerate() {
        let mean = late.iter().map(|d| d[i]).sum::<f64>() / n;
        let rms = (late.iter().map(|d| (d[i] - want).powi(2)).sum::<f64>() / n).sqrt();
        assert!(
            (mean - want).abs() < 0.05,
            "axis {i}: mean {mean} vs {want}"
        );
        assert!(rms < 0.15, "axis {i}: rms error {rms}");
    }
}

#[test]
fn the_truth_mode_observer_finds_a_constant_force_within_six_time_constants() {
    let settings = with_disturbance(EstimatorMode::Truth);
    let tau = settings.accel_disturbance_filter_s;
    let run = fly(&settings, &SensorSettings::default(), Flight::Pushed, 5.0);
    // e^{−6} = 0.25 %, and one sample's delay of the two-sample mean.
    assert_converged(&run, 6.0 * tau, 0.01);
    // Exact for a constant force: it converges to F/m, not near it.
    assert_converged(&run, 3.5, 1e-6);
    // With d the velocity is exact again, as without a force.
    let worst = run
        .iter()
        .filter(|x| x.t >= FORCE_AT_S + 3.5)
        .map(|x| x.velocity_err)
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "velocity error {worst} m/s");
}

#[test]
fn without_the_state_the_disturbance_is_zero() {
    for mode in [EstimatorMode::Kalman, EstimatorMode::Truth] {
        let settings = EstimatorSettings {
            mode,
            ..Default::default()
        };
        assert!(!settings.accel_disturbance_state);
        let run = fly(&settings, &noisy(), Flight::Pushed, 3.0);
        assert!(run.iter().all(|x| x.d == [0.0; 3]));
    }
}

#[test]
fn the_ground_carrying_the_vehicle_is_not_a_disturbance() {
    // At rest with the rotors stopped the model expects a fall of g the
    // ground does not allow: learnt as a disturbance it would be ≈ 9.81
    // m/s² upwards, and an offset-free loop would not take off.
    for (mode, sensors) in [
        (EstimatorMode::Kalman, SensorSettings::default()),
        (EstimatorMode::Kalman, noisy()),
        (EstimatorMode::Truth, SensorSettings::default()),
    ] {
        let run = fly(&with_disturbance(mode), &sensors, Flight::Grounded, 5.0);
        let worst = run
            .iter()
            .flat_map(|x| x.d.map(f64::abs))
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "{mode:?}: |d| up to {worst} m/s²");
    }
}
