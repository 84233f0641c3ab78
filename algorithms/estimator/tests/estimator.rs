//! The estimator on flights of the thesis plant with the model's sensors.

use quadmpc_estimator::{Estimator, EstimatorError};
use quadmpc_model::{Plant, Sensors, euler_rate_matrix};
use shared_types::scenario::{EstimatorMode, EstimatorSettings, PlantModel, SensorSettings};
use shared_types::{SensorReading, StateEstimate, VehicleParams, VehicleState};

const TS: f64 = 0.01;

struct Sample {
    truth: VehicleState,
    reading: SensorReading,
    est: StateEstimate,
    /// The estimated angular-acceleration disturbance after this reading.
    w: [f64; 3],
}

/// Amplitudes and rates of the torques `A cos ωt` of [`fly`].
const TORQUE: [(f64, f64); 3] = [(0.01, 2.0), (-0.0075, 1.5), (0.0025, 1.0)];

/// Open-loop flight from 50 m at hover thrust under torques `A cos ωt`,
/// started at the angles `−A/(I ω²)` so each angle swings about zero. The
/// readings report the applied torques minus `bias`: to the estimator the
/// plant feels an unmodelled moment `bias`.
fn fly(
    est: &mut Estimator,
    sensors: &SensorSettings,
    duration_s: f64,
    bias: [f64; 3],
) -> Vec<Sample> {
    let v = VehicleParams::default();
    let start = VehicleState {
        position: [0.0, 0.0, 50.0],
        attitude: [0, 1, 2].map(|i| -TORQUE[i].0 / (v.inertia_kg_m2[i] * TORQUE[i].1.powi(2))),
        rotor_rpm: [v.hover_rpm(); 4],
        ..Default::default()
    };
    let mut plant = Plant::new(PlantModel::Thesis, &v, 0.001, false).with_state(&start);
    let mut sensors = Sensors::new(sensors, 0.0, 7);
    let mut reported = [v.weight_n(), 0.0, 0.0, 0.0];
    let mut out = Vec::new();
    for k in 0..(duration_s / TS).round() as u64 {
        let t = k as f64 * TS;
        let truth = plant.state();
        let reading = sensors.measure(k, t, &truth, reported);
        let e = est.step(&reading);
        out.push(Sample {
            truth,
            reading,
            est: e,
            w: est.angular_accel_disturbance(),
        });
        let mut u = [v.weight_n(), 0.0, 0.0, 0.0];
        for i in 0..3 {
            u[i + 1] = TORQUE[i].0 * (TORQUE[i].1 * t).cos();
        }
        let applied = plant.advance(u, TS);
        reported = applied;
        for i in 0..3 {
            reported[i + 1] -= bias[i];
        }
    }
    out
}

fn rms(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> f64 {
    (samples.iter().map(|s| f(s).powi(2)).sum::<f64>() / samples.len() as f64).sqrt()
}

fn noisy() -> SensorSettings {
    SensorSettings {
        attitude_sigma_rad: 0.02,
        body_rate_sigma_rad_s: 0.05,
        position_sigma_m: 0.1,
        seed: 1,
    }
}

fn kalman(sensors: &SensorSettings) -> Estimator {
    Estimator::new(
        &EstimatorSettings::default(),
        sensors,
        &VehicleParams::default(),
        TS,
        0.0,
    )
    .unwrap()
}

#[test]
fn kalman_converges_on_a_known_flight_and_beats_the_raw_measurements() {
    let s = noisy();
    let mut est = kalman(&s);
    let run = fly(&mut est, &s, 10.0, [0.0; 3]);
    let settled = &run[100..];
    for i in 0..3 {
        let raw = rms(settled, |x| x.reading.attitude[i] - x.truth.attitude[i]);
        let kf = rms(settled, |x| x.est.attitude[i] - x.truth.attitude[i]);
        assert!(kf < 0.5 * raw, "angle {i}: estimate {kf} vs raw {raw}");
        let raw_rate = rms(settled, |x| {
            let [r, p, _] = x.reading.attitude;
            let eta = euler_rate_matrix(r, p) * nalgebra::Vector3::from(x.reading.body_rates);
            eta[i] - x.truth.euler_rates[i]
        });
        let kf_rate = rms(settled, |x| x.est.euler_rates[i] - x.truth.euler_rates[i]);
        assert!(
            kf_rate < 0.8 * raw_rate,
            "rate {i}: estimate {kf_rate} vs raw {raw_rate}"
        );
        let raw_pos = rms(settled, |x| x.reading.position[i] - x.truth.position[i]);
        let kf_pos = rms(settled, |x| x.est.position[i] - x.truth.position[i]);
        assert!(
            kf_pos < 0.5 * raw_pos,
            "position {i}: estimate {kf_pos} vs raw {raw_pos}"
        );
        let kf_vel = rms(settled, |x| x.est.velocity[i] - x.truth.velocity[i]);
        assert!(kf_vel < 0.15, "velocity {i}: rms error {kf_vel} m/s");
    }
    // The flight really moved: the test is not of a vehicle at rest.
    let last = &run.last().unwrap().truth;
    assert!(
        last.position[0].abs() + last.position[1].abs() > 1.0,
        "{last:?}"
    );
}

#[test]
fn noise_free_sensors_give_the_true_state() {
    let s = SensorSettings::default();
    let mut est = kalman(&s);
    let run = fly(&mut est, &s, 5.0, [0.0; 3]);
    for x in &run[10..] {
        for i in 0..3 {
            assert!((x.est.attitude[i] - x.truth.attitude[i]).abs() < 1e-5);
            assert!((x.est.euler_rates[i] - x.truth.euler_rates[i]).abs() < 1e-4);
            assert!((x.est.position[i] - x.truth.position[i]).abs() < 1e-5);
        }
    }
}

#[test]
fn the_disturbance_state_finds_an_unmodelled_torque() {
    let v = VehicleParams::default();
    // 0.5 rad/s² on each axis.
    let bias = [0, 1, 2].map(|i| [0.5, -0.5, 0.5][i] * v.inertia_kg_m2[i]);
    let s = SensorSettings {
        attitude_sigma_rad: 0.002,
        body_rate_sigma_rad_s: 0.005,
        ..noisy()
    };
    let mut est = kalman(&s);
    let run = fly(&mut est, &s, 6.0, bias);
    let last = &run[300..];
    for (i, b) in bias.iter().enumerate() {
        let expect = b / v.inertia_kg_m2[i];
        let mean = last.iter().map(|x| x.w[i]).sum::<f64>() / last.len() as f64;
        assert!((mean - expect).abs() < 0.05, "axis {i}: {mean} vs {expect}");
    }
    // Where the filter leans on the model (little process noise), the
    // unmodelled moment biases the estimates unless w absorbs it.
    let trusting = |disturbance_state| EstimatorSettings {
        angular_accel_sigma_rad_s2: 0.2,
        disturbance_state,
        ..Default::default()
    };
    let rate_err = |settings: &EstimatorSettings| {
        let mut e = Estimator::new(settings, &s, &v, TS, 0.0).unwrap();
        let run = fly(&mut e, &s, 6.0, bias);
        rms(&run[300..], |x| {
            x.est.euler_rates[0] - x.truth.euler_rates[0]
        })
    };
    let (with, without) = (rate_err(&trusting(true)), rate_err(&trusting(false)));
    assert!(
        with < 0.5 * without,
        "roll-rate error {with} with the state, {without} without"
    );
    let mut plain = Estimator::new(&trusting(false), &s, &v, TS, 0.0).unwrap();
    fly(&mut plain, &s, 1.0, bias);
    assert_eq!(plain.angular_accel_disturbance(), [0.0; 3]);
}

#[test]
fn truth_mode_passes_the_measurements_through() {
    let s = noisy();
    let settings = EstimatorSettings {
        mode: EstimatorMode::Truth,
        ..Default::default()
    };
    let mut est = Estimator::new(&settings, &s, &VehicleParams::default(), TS, 0.05).unwrap();
    for x in fly(&mut est, &s, 2.0, [0.0; 3]) {
        assert_eq!(x.est.attitude, x.reading.attitude);
        assert_eq!(x.est.position, x.reading.position);
        assert_eq!(x.est.applied, x.reading.applied);
        assert_eq!(x.est.angular_accel_disturbance, [0.0; 3]);
        let [r, p, _] = x.reading.attitude;
        let eta = euler_rate_matrix(r, p) * nalgebra::Vector3::from(x.reading.body_rates);
        assert_eq!(x.est.euler_rates, <[f64; 3]>::from(eta));
    }
}

#[test]
fn truth_mode_velocity_is_exact_under_constant_acceleration() {
    // Level, no torques, 1.3 × weight: a constant 0.3 g climb.
    let v = VehicleParams::default();
    let s = SensorSettings::default();
    let settings = EstimatorSettings {
        mode: EstimatorMode::Truth,
        ..Default::default()
    };
    let mut est = Estimator::new(&settings, &s, &v, TS, 0.0).unwrap();
    let start = VehicleState {
        position: [0.0, 0.0, 1.0],
        velocity: [0.5, -0.2, 0.0],
        rotor_rpm: [v.hover_rpm(); 4],
        ..Default::default()
    };
    let mut plant = Plant::new(PlantModel::Thesis, &v, 0.001, false).with_state(&start);
    let mut sensors = Sensors::new(&s, 0.0, 1);
    let mut applied = [v.weight_n(), 0.0, 0.0, 0.0];
    for k in 0..200 {
        let truth = plant.state();
        let e = est.step(&sensors.measure(k, k as f64 * TS, &truth, applied));
        if k > 0 {
            for i in 0..3 {
                assert!(
                    (e.velocity[i] - truth.velocity[i]).abs() < 1e-9,
                    "tick {k} axis {i}: {} vs {}",
                    e.velocity[i],
                    truth.velocity[i]
                );
            }
        }
        applied = plant.advance([1.3 * v.weight_n(), 0.0, 0.0, 0.0], TS);
    }
}

#[test]
fn bad_settings_are_named() {
    let v = VehicleParams::default();
    let s = SensorSettings {
        body_rate_sigma_rad_s: -1.0,
        ..Default::default()
    };
    let err = Estimator::new(&EstimatorSettings::default(), &s, &v, TS, 0.0).unwrap_err();
    assert!(
        matches!(err, EstimatorError::Settings("body_rate_sigma_rad_s", _)),
        "{err}"
    );
    let err = Estimator::new(
        &EstimatorSettings::default(),
        &SensorSettings::default(),
        &v,
        0.0,
        0.0,
    )
    .unwrap_err();
    assert!(err.to_string().contains("ts_s"), "{err}");
}
