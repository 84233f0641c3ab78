//! Writes the small fixed run directory the dashboard's snapshot tests read
//! (`dashboard/tests/data/small-run/`). It is TEST INPUT, not a result: the
//! "flights" are analytic — a circle followed through a first-order lag, and a
//! second-order step response — so the pictures have known shapes.
//!
//! cargo run -p quadmpc-dashboard --example make_fixture_run -- dashboard/tests/data/small-run

use shared_types::VehicleParams;
use shared_types::outputs::*;
use std::collections::BTreeMap;
use std::path::Path;

const SCENARIO: &str = "fixture: analytic circle with lag (test input, not a simulation)";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .ok_or("usage: make_fixture_run DIR")?;
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir.join("telemetry"))?;
    let mut metrics = RunMetrics::new(SCENARIO, "fixture");
    metrics.started = "2026-01-01T00:00:00Z".into();
    metrics.complete = true;

    for (controller, lag_s, mpc_us) in [("lmpc", 0.6, 180.0), ("nmpc", 0.3, 900.0)] {
        let flight = format!("tracking/circle/{controller}");
        let rows = circle_with_lag(controller, lag_s, mpc_us);
        metrics
            .tracking
            .push(tracking_metrics(&flight, controller, &rows));
        metrics.services.push(services(&flight, &rows));
        write_csv(dir, &flight, &rows)?;
    }
    let flight = "attitude-thesis/step/nmpc".to_string();
    let rows = step_response();
    metrics.attitude.push(attitude_metrics(&flight, &rows));
    metrics.services.push(services(&flight, &rows));
    write_csv(dir, &flight, &rows)?;

    std::fs::write(
        dir.join("metrics.json"),
        serde_json::to_string_pretty(&metrics)? + "\n",
    )?;
    println!("wrote {}", dir.display());
    Ok(())
}

/// The thesis's circle (x = 2 sin 0.3t, y = 2 − 2 cos 0.3t, z = 3, take-off
/// at 1 s, path from 2 s), sped up to 0.6 rad/s and 12 s so the file is small;
/// the "vehicle" follows the reference through a first-order lag.
fn circle_with_lag(controller: &str, lag_s: f64, mpc_us: f64) -> Vec<TelemetryRow> {
    let v = VehicleParams::default();
    let dt = 0.05;
    let w = 0.6;
    let reference = |t: f64| {
        let z = if t >= 1.0 { 3.0 } else { 0.0 };
        let s = (t - 2.0).max(0.0);
        [2.0 * (w * s).sin(), 2.0 - 2.0 * (w * s).cos(), z]
    };
    let n = 241;
    let mut pos = vec![[0.0; 3]; n];
    for i in 1..n {
        let r = reference(i as f64 * dt);
        let a = dt / (lag_s + dt);
        pos[i] = std::array::from_fn(|k| pos[i - 1][k] + a * (r[k] - pos[i - 1][k]));
    }
    let diff = |p: &[[f64; 3]], i: usize| -> [f64; 3] {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        std::array::from_fn(|k| (p[b][k] - p[a][k]) / ((b - a) as f64 * dt))
    };
    let vel: Vec<[f64; 3]> = (0..n).map(|i| diff(&pos, i)).collect();
    let acc: Vec<[f64; 3]> = (0..n).map(|i| diff(&vel, i)).collect();
    let g = v.gravity_m_s2;
    // Small-angle inverse of the translational model (frames: docs/conventions.md): pitch gives +x, roll gives −y.
    let att: Vec<[f64; 3]> = acc.iter().map(|a| [-a[1] / g, a[0] / g, 0.0]).collect();
    let rate: Vec<[f64; 3]> = (0..n).map(|i| diff(&att, i)).collect();
    let ang_acc: Vec<[f64; 3]> = (0..n).map(|i| diff(&rate, i)).collect();
    let [u2_max, u3_max, u4_max] = v.torque_limits_nm();
    (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            let r = reference(t);
            let (p, vv, a, e, de, dde) = (pos[i], vel[i], acc[i], att[i], rate[i], ang_acc[i]);
            // The attitude reference leads the attitude by one tick.
            let cmd = att[(i + 1).min(n - 1)];
            let u1 =
                (v.mass_kg * (g + a[2]) / (e[0].cos() * e[1].cos())).clamp(0.0, v.max_thrust_n());
            let rotor = v.hover_rpm() * (u1 / v.weight_n()).sqrt();
            TelemetryRow {
                tick: i as u64,
                t_s: t,
                ref_x_m: r[0],
                ref_y_m: r[1],
                ref_z_m: r[2],
                ref_yaw_rad: 0.0,
                cmd_thrust_n: u1,
                cmd_roll_rad: cmd[0],
                cmd_pitch_rad: cmd[1],
                cmd_yaw_rad: 0.0,
                x_m: p[0],
                y_m: p[1],
                z_m: p[2],
                vx_m_s: vv[0],
                vy_m_s: vv[1],
                vz_m_s: vv[2],
                roll_rad: e[0],
                pitch_rad: e[1],
                yaw_rad: e[2],
                roll_rate_rad_s: de[0],
                pitch_rate_rad_s: de[1],
                yaw_rate_rad_s: de[2],
                est_x_m: p[0],
                est_y_m: p[1],
                est_z_m: p[2],
                est_roll_rad: e[0],
                est_pitch_rad: e[1],
                est_yaw_rad: e[2],
                u1_n: u1,
                u2_nm: (v.inertia_kg_m2[0] * dde[0]).clamp(-u2_max, u2_max),
                u3_nm: (v.inertia_kg_m2[1] * dde[1]).clamp(-u3_max, u3_max),
                u4_nm: (0.02 * (3.0 * t).sin()).clamp(-u4_max, u4_max),
                rotor1_rpm: rotor,
                rotor2_rpm: rotor,
                rotor3_rpm: rotor,
                rotor4_rpm: rotor,
                controller: controller.into(),
                controller_id: if controller == "lmpc" { 1 } else { 3 },
                missed_ticks: 0,
                solver_iterations: if controller == "lmpc" { 4 } else { 1 },
                solve_status: 0,
                trajectory_us: 3.0,
                position_pid_us: 2.0,
                attitude_mpc_us: mpc_us * (1.0 + 0.2 * (0.7 * t).sin()),
                plant_us: 40.0,
                estimator_us: 5.0,
                mass_estimate_kg: v.mass_kg,
                inertia_estimate_xx_kg_m2: v.inertia_kg_m2[0],
                inertia_estimate_yy_kg_m2: v.inertia_kg_m2[1],
                inertia_estimate_zz_kg_m2: v.inertia_kg_m2[2],
                // No MPC commanded these: the columns stay 0, as in a run
                // recorded before they existed.
                ..Default::default()
            }
        })
        .collect()
}

/// 1 rad steps on roll, pitch and yaw at t = 0.5 s, answered by a second-order
/// system (ζ = 0.6, ωn = 8 rad/s), sampled at the thesis's attitude Ts of 0.1 s.
fn step_response() -> Vec<TelemetryRow> {
    let v = VehicleParams::default();
    let (zeta, wn, dt, t0) = (0.6_f64, 8.0_f64, 0.1, 0.5);
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let phi = zeta.acos();
    let y = |t: f64| {
        if t < t0 {
            return 0.0;
        }
        let s = t - t0;
        1.0 - (-zeta * wn * s).exp() * (wd * s + phi).sin() / phi.sin()
    };
    let accel = |t: f64| {
        let h = 1e-3;
        (y(t + h) - 2.0 * y(t) + y(t - h)) / (h * h)
    };
    let [u2_max, u3_max, u4_max] = v.torque_limits_nm();
    (0..=50)
        .map(|i| {
            let t = i as f64 * dt;
            let step = if t >= t0 { 1.0 } else { 0.0 };
            let e = y(t);
            let rate = (y(t + 1e-3) - y(t - 1e-3)) / 2e-3;
            TelemetryRow {
                tick: i,
                t_s: t,
                cmd_thrust_n: v.weight_n(),
                cmd_roll_rad: step,
                cmd_pitch_rad: step,
                cmd_yaw_rad: step,
                roll_rad: e,
                pitch_rad: e,
                yaw_rad: e,
                roll_rate_rad_s: rate,
                pitch_rate_rad_s: rate,
                yaw_rate_rad_s: rate,
                est_roll_rad: e,
                est_pitch_rad: e,
                est_yaw_rad: e,
                u1_n: v.weight_n(),
                u2_nm: (v.inertia_kg_m2[0] * accel(t)).clamp(-u2_max, u2_max),
                u3_nm: (v.inertia_kg_m2[1] * accel(t)).clamp(-u3_max, u3_max),
                u4_nm: (v.inertia_kg_m2[2] * accel(t)).clamp(-u4_max, u4_max),
                rotor1_rpm: v.hover_rpm(),
                rotor2_rpm: v.hover_rpm(),
                rotor3_rpm: v.hover_rpm(),
                rotor4_rpm: v.hover_rpm(),
                controller: "nmpc".into(),
                controller_id: 3,
                solver_iterations: 1,
                attitude_mpc_us: 700.0 + 300.0 * (-(t - t0).abs()).exp(),
                plant_us: 40.0,
                ..Default::default()
            }
        })
        .collect()
}

fn tracking_metrics(flight: &str, controller: &str, rows: &[TelemetryRow]) -> TrackingMetrics {
    let dt = rows[1].t_s - rows[0].t_s;
    let err = |r: &TelemetryRow| [r.ref_x_m - r.x_m, r.ref_y_m - r.y_m, r.ref_z_m - r.z_m];
    let n = rows.len() as f64;
    let per_axis = |f: &dyn Fn([f64; 3]) -> [f64; 3], agg: fn(f64, f64) -> f64, init: f64| {
        rows.iter()
            .map(|r| f(err(r)))
            .fold([init; 3], |a, e| std::array::from_fn(|k| agg(a[k], e[k])))
    };
    let sq = per_axis(&|e| e.map(|v| v * v), |a, b| a + b, 0.0);
    let abs = per_axis(&|e| e.map(f64::abs), |a, b| a + b, 0.0);
    let max = per_axis(&|e| e.map(f64::abs), f64::max, 0.0);
    let xyz = |a: [f64; 3]| Xyz {
        x: a[0],
        y: a[1],
        z: a[2],
    };
    let u = |f, g| integral(rows, dt, f, g);
    let effort = |g: fn(f64) -> f64| U1234 {
        u1: u(|r| r.u1_n, g),
        u2: u(|r| r.u2_nm, g),
        u3: u(|r| r.u3_nm, g),
        u4: u(|r| r.u4_nm, g),
    };
    let signed = U1234 {
        u1: u(|r| r.u1_n, |v| v).abs(),
        u2: u(|r| r.u2_nm, |v| v).abs(),
        u3: u(|r| r.u3_nm, |v| v).abs(),
        u4: u(|r| r.u4_nm, |v| v).abs(),
    };
    TrackingMetrics {
        flight: flight.into(),
        trajectory: "circle".into(),
        controller: controller.into(),
        disturbance_sigma_rad: 0.0,
        position_feedforward: false,
        rmse_m: xyz(sq.map(|s| (s / n).sqrt())),
        iae_m_s: xyz(abs.map(|s| s * dt)),
        max_err_m: xyz(max),
        // The fixture's tables show the whole flight only.
        window_start_s: 0.0,
        rmse_window_m: None,
        iae_window_m_s: None,
        max_err_window_m: None,
        effort_abs: effort(f64::abs),
        effort_sq: effort(|v| v * v),
        effort_signed_abs: signed,
        ticks: rows.len() as u64,
        missed_ticks: 0,
        diverged: false,
        diagnosis: None,
        torque_sat_frac: U234::default(),
        torque_sat_frac_commanded: U234::default(),
        chatter_per_s: U234::default(),
        flown_by: Vec::new(),
        ts_s: 0.01,
        np: if controller == "nmpc" { 20 } else { 30 },
        nc: 6,
        wall_s: 1.0,
        complete: true,
    }
}

/// ∫ g(f(row)) dt over the rows, by the rectangle rule.
fn integral(rows: &[TelemetryRow], dt: f64, f: fn(&TelemetryRow) -> f64, g: fn(f64) -> f64) -> f64 {
    rows.iter().map(|r| g(f(r))).sum::<f64>() * dt
}

fn attitude_metrics(flight: &str, rows: &[TelemetryRow]) -> AttitudeMetrics {
    let dt = rows[1].t_s - rows[0].t_s;
    let peak = rows.iter().map(|r| r.roll_rad).fold(0.0, f64::max);
    let overshoot = 100.0 * (peak - 1.0);
    // Last sample outside the 2 % band, measured from the step at 0.5 s.
    let settling = rows
        .iter()
        .filter(|r| (r.roll_rad - r.cmd_roll_rad).abs() > 0.02)
        .map(|r| r.t_s)
        .fold(0.0, f64::max)
        + dt
        - 0.5;
    let rise = rows.iter().find(|r| r.roll_rad >= 0.9).map(|r| r.t_s - 0.5);
    let rmse = (rows
        .iter()
        .map(|r| (r.cmd_roll_rad - r.roll_rad).powi(2))
        .sum::<f64>()
        / rows.len() as f64)
        .sqrt();
    let int = |f, g| integral(rows, dt, f, g);
    let effort = |g: fn(f64) -> f64| U234 {
        u2: int(|r| r.u2_nm, g),
        u3: int(|r| r.u3_nm, g),
        u4: int(|r| r.u4_nm, g),
    };
    let signed = effort(|v| v);
    fn all<T: Copy>(v: T) -> Rpy<T> {
        Rpy {
            roll: v,
            pitch: v,
            yaw: v,
        }
    }
    AttitudeMetrics {
        flight: flight.into(),
        test: "step".into(),
        controller: "nmpc".into(),
        // Measured at the samples this example makes: no plant trace.
        trace_step_s: None,
        overshoot_pct: all(overshoot),
        overshoot_sampled_pct: all(overshoot),
        settling_s: all(Some(settling)),
        rise_s: all(rise),
        rmse_rad: all(rmse),
        effort_abs: effort(f64::abs),
        effort_sq: effort(|v| v * v),
        effort_signed_abs: U234 {
            u2: signed.u2.abs(),
            u3: signed.u3.abs(),
            u4: signed.u4.abs(),
        },
        solve_us: Percentiles {
            median: 700.0,
            p99: 990.0,
            max: 1000.0,
        },
        ts_s: 0.1,
        np: 20,
        nc: 3,
        diverged: false,
        diagnosis: None,
        complete: true,
    }
}

fn services(flight: &str, rows: &[TelemetryRow]) -> FlightServices {
    let pct = |f: fn(&TelemetryRow) -> f64| {
        let mut v: Vec<f64> = rows.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Percentiles {
            median: at(0.5),
            p99: at(0.99),
            max: at(1.0),
        }
    };
    let services: BTreeMap<String, ServiceMetrics> = shared_types::graph::LOOP
        .iter()
        .enumerate()
        .map(|(i, node)| {
            let name = node.service.name();
            let m = ServiceMetrics {
                pid: 1000 + i as u32,
                messages: rows.len() as u64,
                compute_us: pct(node.compute_us),
                rejected: 0,
                lost: 0,
            };
            (name.to_string(), m)
        })
        .collect();
    FlightServices {
        flight: flight.into(),
        services,
        ticks_per_s: 2500.0,
        ipc_share: 0.3,
        placement: "CPU 0".into(),
        ..Default::default()
    }
}

fn write_csv(
    dir: &Path,
    flight: &str,
    rows: &[TelemetryRow],
) -> Result<(), Box<dyn std::error::Error>> {
    // Six decimals keep the fixture small and still exact enough to draw.
    let mut text = csv::Writer::from_writer(Vec::new());
    for r in rows {
        text.serialize(r)?;
    }
    let text = text.into_inner()?;
    let mut reader = csv::Reader::from_reader(text.as_slice());
    let mut w = csv::Writer::from_path(dir.join(telemetry_file(flight)))?;
    w.write_record(reader.headers()?)?;
    for record in reader.records() {
        let record = record?;
        let short = record.iter().map(|f| match f.parse::<f64>() {
            Ok(v) if f.contains('.') => format!("{v:.6}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string(),
            _ => f.to_string(),
        });
        w.write_record(short)?;
    }
    w.flush()?;
    Ok(())
}
