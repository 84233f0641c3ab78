use super::*;
use shared_types::scenario::Scenario;
use std::f64::consts::PI;

fn grid(dt: f64, n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64 * dt).collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn rmse_iae_and_max_of_a_sine() {
    // Ten whole periods of A sin ωt: RMSE = A/√2, ∫|e| = 4A/ω per period.
    let (a, w, dt) = (0.7, 2.0, 1e-4);
    let period = 2.0 * PI / w;
    let n = (10.0 * period / dt).round() as usize;
    let e: Vec<f64> = grid(dt, n).iter().map(|t| a * (w * t).sin()).collect();
    assert!(close(rmse(&e), a / 2f64.sqrt(), 1e-6), "{}", rmse(&e));
    assert!(
        close(iae(&e, dt), 10.0 * 4.0 * a / w, 1e-3),
        "{}",
        iae(&e, dt)
    );
    assert!(close(max_abs(&e), a, 1e-6));
    assert_eq!(rmse(&[]), 0.0);
    assert_eq!(max_abs(&[-3.0, 2.0]), 3.0);
}

#[test]
fn effort_of_a_symmetric_input_cancels_only_in_the_signed_measure() {
    // +1 for 1 s then −1 for 1 s at dt = 0.01.
    let u: Vec<f64> = (0..200).map(|k| if k < 100 { 1.0 } else { -1.0 }).collect();
    let e = effort(&u, 0.01);
    assert!(close(e.abs, 2.0, 1e-12));
    assert!(close(e.sq, 2.0, 1e-12));
    assert!(close(e.signed_abs, 0.0, 1e-12));
    let e = effort(&[-0.5; 10], 0.1);
    assert!(
        close(e.abs, 0.5, 1e-12) && close(e.sq, 0.25, 1e-12) && close(e.signed_abs, 0.5, 1e-12)
    );
}

#[test]
fn saturation_share_counts_samples_at_the_limit() {
    let u = [1.257, -1.257, 0.3, 1.2569, 0.0, -0.1, 1.0, -1.252, 1.25];
    // 1.2569 and 1.252 are within 0.5 % of 1.257; 1.25 and 1.0 are not.
    assert!(close(saturation_share(&u, 1.257), 4.0 / 9.0, 1e-12));
    assert_eq!(saturation_share(&[], 1.0), 0.0);
}

#[test]
fn percentiles_of_known_samples() {
    let s: Vec<f64> = (1..=100).rev().map(f64::from).collect();
    let p = percentiles(&s);
    assert!(close(p.median, 50.5, 1e-12), "{p:?}");
    assert!(close(p.p99, 99.01, 1e-9), "{p:?}");
    assert_eq!(p.max, 100.0);
    let p = percentiles(&[3.0, f64::NAN, 1.0, 2.0]);
    assert_eq!((p.median, p.max), (2.0, 3.0));
    assert_eq!(percentiles(&[]), Percentiles::default());
    assert_eq!(percentiles(&[7.0]).p99, 7.0);
}

#[test]
fn first_order_step_has_analytic_rise_and_settling() {
    // y = 1 − exp(−t/τ): rise 10–90 % = τ ln 9, 2 % settling = τ ln 50, no overshoot.
    let (tau, dt) = (0.4, 1e-3);
    let t = grid(dt, 5000);
    let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t / tau).exp()).collect();
    let s = step_response(&t, &y, 0.0, 1.0, 0.0);
    assert_eq!(s.overshoot_pct, 0.0);
    assert!(close(s.rise_s.unwrap(), tau * 9f64.ln(), 1e-5), "{s:?}");
    assert!(
        close(s.settling_s.unwrap(), tau * 50f64.ln(), 1e-5),
        "{s:?}"
    );
}

/// Unit step response of ωn²/(s² + 2ζωn s + ωn²).
fn second_order(zeta: f64, wn: f64, t: f64) -> f64 {
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    1.0 - (-zeta * wn * t).exp()
        * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin())
}

#[test]
fn second_order_step_overshoot_and_settling() {
    let dt = 1e-3;
    for (zeta, wn) in [(0.2, 5.0), (0.5, 3.0), (0.7, 10.0)] {
        // A step from 0.5 to 2.0 applied at 1 s: metrics are relative to the step.
        let t = grid(dt, 15_000);
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.0 {
                    0.5
                } else {
                    0.5 + 1.5 * second_order(zeta, wn, t - 1.0)
                }
            })
            .collect();
        let s = step_response(&t, &y, 0.5, 2.0, 1.0);
        let expected = 100.0 * (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(
            close(s.overshoot_pct, expected, 1e-3),
            "ζ={zeta}: {} vs {expected}",
            s.overshoot_pct
        );
        // Settling: on the band edge there, inside it for ever after, and no
        // later than where the decay envelope enters the band.
        let ts = s.settling_s.unwrap();
        assert!(
            close((second_order(zeta, wn, ts) - 1.0).abs(), 0.02, 1e-4),
            "ζ={zeta}: at {ts}"
        );
        let mut tt = ts + 1e-4;
        while tt < 14.0 {
            assert!(
                (second_order(zeta, wn, tt) - 1.0).abs() <= 0.02 + 1e-9,
                "ζ={zeta}: leaves the band at {tt}"
            );
            tt += 1e-3;
        }
        let envelope = (1.0 / (0.02 * (1.0 - zeta * zeta).sqrt())).ln() / (zeta * wn);
        assert!(ts <= envelope, "ζ={zeta}: {ts} > envelope {envelope}");
        assert!(ts > 0.5 * envelope, "ζ={zeta}: {ts} implausibly early");
    }
}

#[test]
fn negative_step_and_never_settling_response() {
    let t = grid(0.01, 1000);
    // Mirror image of a first-order step from 1 down to −1.
    let y: Vec<f64> = t
        .iter()
        .map(|t| 1.0 - 2.0 * (1.0 - (-t / 0.5).exp()))
        .collect();
    let s = step_response(&t, &y, 1.0, -1.0, 0.0);
    assert_eq!(s.overshoot_pct, 0.0);
    assert!(
        close(s.settling_s.unwrap(), 0.5 * 50f64.ln(), 1e-3),
        "{s:?}"
    );
    // Sustained oscillation around the target never settles.
    let y: Vec<f64> = t.iter().map(|t| 1.0 + 0.3 * (5.0 * t).sin()).collect();
    let s = step_response(&t, &y, 0.0, 1.0, 0.0);
    assert_eq!(s.settling_s, None);
    assert!(close(s.overshoot_pct, 30.0, 0.1));
    // Never reaching 90 %: no rise time, no settling.
    let y = vec![0.5; 1000];
    let s = step_response(&t, &y, 0.0, 1.0, 0.0);
    assert_eq!((s.rise_s, s.settling_s), (None, None));
}

fn plan(src: &str) -> FlightPlan {
    Scenario::parse(src).unwrap().flights().remove(0)
}

#[test]
fn tracking_metrics_from_telemetry() {
    let p = plan(
        "name = \"t\"\n[[experiments]]\nname = \"e\"\nkind = \"tracking\"\ntrajectories = [\"circle\"]\ncontrollers = [\"nmpc\"]\nduration_s = 2.0\n",
    );
    let limits = p.vehicle.torque_limits_nm();
    let rows: Vec<TelemetryRow> = (0..200)
        .map(|k| TelemetryRow {
            tick: k,
            t_s: k as f64 * 0.01,
            ref_x_m: 1.0,
            x_m: 0.9,
            ref_y_m: 0.0,
            y_m: if k % 2 == 0 { 0.2 } else { -0.2 },
            ref_z_m: 3.0,
            z_m: 3.0,
            u1_n: 15.0,
            u2_nm: if k < 50 { limits[0] } else { 0.0 },
            u4_nm: -limits[2],
            // The MPC asked for U2's limit on every tick, the rotors gave
            // it on a quarter of them; U4 the other way round.
            mpc_u2_nm: limits[0],
            mpc_u4_nm: if k < 50 { -limits[2] } else { 0.0 },
            // Bang-bang from tick 100 on: 99 switches in the flight's 1.99 s.
            u3_nm: match k {
                0..100 => 0.0,
                _ if k % 2 == 0 => limits[1],
                _ => -limits[1],
            },
            missed_ticks: k / 100,
            controller: if k < 150 { "nmpc" } else { "fallback-pd" }.into(),
            ..Default::default()
        })
        .collect();
    let m = tracking(&p, &rows);
    assert!(m.chatter_per_s.u2 == 0.0 && m.chatter_per_s.u4 == 0.0);
    assert!(
        close(m.chatter_per_s.u3, 99.0 / 1.99, 1e-9),
        "{:?}",
        m.chatter_per_s
    );
    let flown: Vec<(&str, f64)> = m
        .flown_by
        .iter()
        .map(|f| (f.controller.as_str(), f.share))
        .collect();
    assert_eq!(flown, [("nmpc", 0.75), ("fallback-pd", 0.25)]);
    assert_eq!(m.flight, "e/circle/nmpc");
    assert_eq!(m.trajectory, "circle");
    assert!(close(m.rmse_m.x, 0.1, 1e-12) && close(m.rmse_m.y, 0.2, 1e-12) && m.rmse_m.z == 0.0);
    assert!(close(m.iae_m_s.x, 0.1 * 2.0, 1e-12) && close(m.iae_m_s.y, 0.2 * 2.0, 1e-12));
    assert!(close(m.max_err_m.y, 0.2, 1e-12));
    assert!(close(m.effort_abs.u1, 30.0, 1e-9) && close(m.effort_sq.u1, 450.0, 1e-9));
    assert!(
        close(m.torque_sat_frac.u2, 0.25, 1e-12)
            && close(m.torque_sat_frac.u3, 0.5, 1e-12)
            && m.torque_sat_frac.u4 == 1.0
    );
    let commanded = m.torque_sat_frac_commanded;
    assert!(commanded.u2 == 1.0 && commanded.u3 == 0.0 && close(commanded.u4, 0.25, 1e-12));
    assert_eq!((m.ticks, m.missed_ticks, m.complete), (200, 1, true));
    assert_eq!((m.np, m.nc, m.ts_s), (20, 6, 0.01));
    assert!(!tracking(&p, &rows[..150]).complete);
    // The flight of 2 s ends before the window (t >= 5 s) starts.
    assert_eq!(m.window_start_s, 5.0);
    assert_eq!(
        (m.rmse_window_m, m.iae_window_m_s, m.max_err_window_m),
        (None, None, None)
    );
}

#[test]
fn the_tracking_window_leaves_out_the_take_off() {
    let p = plan(
        "name = \"t\"\n[reference]\ntracking_window_start_s = 1.5\n[[experiments]]\nname = \"e\"\nkind = \"tracking\"\ntrajectories = [\"circle\"]\ncontrollers = [\"lmpc\"]\nduration_s = 3.0\n",
    );
    // Take-off: 3 m below the reference until t = 1 s; then 0.1 m off in x
    // from t = 1.5 s (tick 150) on.
    let rows: Vec<TelemetryRow> = (0..300)
        .map(|k| {
            let t = k as f64 * 0.01;
            TelemetryRow {
                tick: k,
                t_s: t,
                ref_z_m: 3.0,
                z_m: if t < 1.0 { 0.0 } else { 3.0 },
                ref_x_m: if k >= 150 { 0.1 } else { 0.0 },
                ..Default::default()
            }
        })
        .collect();
    let m = tracking(&p, &rows);
    assert_eq!(m.window_start_s, 1.5);
    assert!(
        close(m.max_err_m.z, 3.0, 1e-12),
        "the whole flight has the take-off"
    );
    let (rmse, iae, max) = (
        m.rmse_window_m.unwrap(),
        m.iae_window_m_s.unwrap(),
        m.max_err_window_m.unwrap(),
    );
    assert_eq!(
        (rmse.z, iae.z, max.z),
        (0.0, 0.0, 0.0),
        "the window has not"
    );
    // All 150 ticks of the window, each 0.1 m off: tick 150 is in it.
    assert!(close(rmse.x, 0.1, 1e-12) && close(max.x, 0.1, 1e-12));
    assert!(close(iae.x, 150.0 * 0.1 * 0.01, 1e-12), "{}", iae.x);
    assert!(close(m.rmse_m.x, 0.1 / 2f64.sqrt(), 1e-12));
}

#[test]
fn attitude_metrics_from_telemetry() {
    let p = plan(
        "name = \"t\"\n[[experiments]]\nname = \"a\"\nkind = \"attitude\"\ntests = [\"step\"]\ncontrollers = [\"lmpc\"]\nduration_s = 10.0\nhorizon = { ts_s = 0.01 }\n",
    );
    let tau = [0.2, 0.3, 0.5];
    let rows: Vec<TelemetryRow> = (0..1000)
        .map(|k| {
            let t = k as f64 * 0.01;
            let y = tau.map(|tau| 1.0 - (-t / tau).exp());
            TelemetryRow {
                tick: k,
                t_s: t,
                cmd_roll_rad: 1.0,
                cmd_pitch_rad: 1.0,
                cmd_yaw_rad: 1.0,
                roll_rad: y[0],
                pitch_rad: y[1],
                yaw_rad: y[2],
                u3_nm: 0.5,
                attitude_mpc_us: (k % 10) as f64,
                ..Default::default()
            }
        })
        .collect();
    let m = attitude(&p, &rows);
    assert_eq!((m.test.as_str(), m.controller.as_str()), ("step", "lmpc"));
    for (got, tau) in [
        (m.settling_s.roll, tau[0]),
        (m.settling_s.pitch, tau[1]),
        (m.settling_s.yaw, tau[2]),
    ] {
        assert!(
            close(got.unwrap(), tau * 50f64.ln(), 2e-3),
            "{got:?} vs {}",
            tau * 50f64.ln()
        );
    }
    assert!(close(m.rise_s.yaw.unwrap(), 0.5 * 9f64.ln(), 2e-3));
    assert_eq!(m.overshoot_pct.roll, 0.0);
    assert!(close(m.effort_abs.u3, 5.0, 1e-9));
    assert!(close(m.solve_us.median, 4.5, 1e-12) && m.solve_us.max == 9.0);
    // RMSE of e = exp(−t/τ) over a long window ≈ √(τ / (2T)).
    assert!(
        close(m.rmse_rad.yaw, (0.5f64 / 20.0).sqrt(), 0.01),
        "{}",
        m.rmse_rad.yaw
    );
    assert!(m.complete);
}
