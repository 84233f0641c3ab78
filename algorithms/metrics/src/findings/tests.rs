use super::*;
use shared_types::outputs::{Rpy, U234, Xyz};

/// A tracking flight on the circle whose horizontal RMSE is `xy`.
fn flight(ctrl: &str, xy: f64) -> TrackingMetrics {
    TrackingMetrics {
        flight: format!("tracking/circle/{ctrl}"),
        trajectory: "circle".into(),
        controller: ctrl.into(),
        // x = y = xy/√2, so that hypot(x, y) = xy.
        rmse_m: Xyz {
            x: xy / 2f64.sqrt(),
            y: xy / 2f64.sqrt(),
            z: 0.5,
        },
        ..Default::default()
    }
}

fn disturbed(ctrl: &str, xy: f64, sigma: f64) -> TrackingMetrics {
    TrackingMetrics {
        flight: format!("tracking/circle/{ctrl}/sigma{sigma}"),
        disturbance_sigma_rad: sigma,
        ..flight(ctrl, xy)
    }
}

fn with_ff(ctrl: &str, xy: f64) -> TrackingMetrics {
    TrackingMetrics {
        position_feedforward: true,
        ..flight(ctrl, xy)
    }
}

fn run(tracking: Vec<TrackingMetrics>) -> RunMetrics {
    let mut m = RunMetrics::new("unit", "lock-step");
    m.tracking = tracking;
    m
}

fn circle(m: &RunMetrics) -> PathFindings {
    let f = Findings::new(m, None);
    assert_eq!(f.paths.len(), 1);
    f.paths[0].clone()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn the_ordering_holds_when_nmpc_is_best_and_lmpc_worst() {
    let m = run(vec![
        flight("lmpc", 0.4),
        flight("fbl-lmpc", 0.2),
        flight("nmpc", 0.1),
    ]);
    let o = circle(&m).ordering.expect("all three flew");
    assert!(o.holds);
    assert!(close(o.lmpc_m, 0.4) && close(o.fbl_lmpc_m, 0.2) && close(o.nmpc_m, 0.1));
    assert!(close(o.spread_pct, 75.0), "{}", o.spread_pct);
    let order = o.ranking().map(|(k, _)| k);
    assert_eq!(
        order,
        [
            ControllerKind::Nmpc,
            ControllerKind::FblLmpc,
            ControllerKind::Lmpc
        ]
    );
}

#[test]
fn nmpc_may_tie_fbl_lmpc_but_fbl_lmpc_must_beat_lmpc() {
    let tie_best = run(vec![
        flight("lmpc", 0.4),
        flight("fbl-lmpc", 0.2),
        flight("nmpc", 0.2),
    ]);
    assert!(circle(&tie_best).ordering.unwrap().holds);
    let tie_worst = run(vec![
        flight("lmpc", 0.2),
        flight("fbl-lmpc", 0.2),
        flight("nmpc", 0.1),
    ]);
    assert!(!circle(&tie_worst).ordering.unwrap().holds);
    let reversed = run(vec![
        flight("lmpc", 0.1),
        flight("fbl-lmpc", 0.2),
        flight("nmpc", 0.3),
    ]);
    let o = circle(&reversed).ordering.unwrap();
    assert!(!o.holds);
    assert_eq!(o.ranking()[0].0, ControllerKind::Lmpc);
}

#[test]
fn the_ordering_is_of_undisturbed_flights_that_finished() {
    let mut nmpc = flight("nmpc", 0.1);
    nmpc.diverged = true;
    let m = run(vec![
        flight("lmpc", 0.4),
        flight("fbl-lmpc", 0.2),
        nmpc,
        disturbed("nmpc", 0.15, 0.05),
        with_ff("nmpc", 0.05),
    ]);
    assert_eq!(circle(&m).ordering, None);
}

#[test]
fn feed_forward_gain_is_per_controller_flown_both_ways() {
    let m = run(vec![
        flight("lmpc", 0.4),
        with_ff("lmpc", 0.1),
        flight("nmpc", 0.2),
        with_ff("fbl-lmpc", 0.1),
    ]);
    let ff = circle(&m).feedforward;
    assert_eq!(ff.len(), 1, "{ff:?}");
    assert_eq!(ff[0].controller, ControllerKind::Lmpc);
    assert!(close(ff[0].plain_m, 0.4) && close(ff[0].feedforward_m, 0.1));
    assert!(close(ff[0].change_pct, -75.0), "{}", ff[0].change_pct);
}

#[test]
fn disturbance_sensitivity_uses_the_largest_sigma_and_counts_divergence_as_worst() {
    let mut lmpc_lost = disturbed("lmpc", 0.0, 0.1);
    lmpc_lost.diverged = true;
    let m = run(vec![
        flight("lmpc", 0.4),
        flight("fbl-lmpc", 0.2),
        flight("nmpc", 0.1),
        lmpc_lost,
        disturbed("fbl-lmpc", 0.3, 0.05),
        disturbed("fbl-lmpc", 0.6, 0.1),
        disturbed("nmpc", 0.12, 0.1),
    ]);
    let p = circle(&m);
    let [l, f, n] = p.disturbance.as_slice() else {
        panic!("{:?}", p.disturbance)
    };
    assert_eq!(l.disturbed, Disturbed::Diverged);
    assert_eq!(l.ratio(), f64::INFINITY);
    assert!(close(f.sigma_rad, 0.1) && close(f.ratio(), 3.0), "{f:?}");
    assert!(close(n.ratio(), 1.2), "{n:?}");
    let d = p.degradation.expect("all three flew disturbed");
    assert!(d.holds);
    assert_eq!(d.largest_gap_pct, f64::INFINITY);
}

#[test]
fn degradation_does_not_hold_when_nmpc_degrades_most() {
    let m = run(vec![
        flight("lmpc", 0.4),
        flight("fbl-lmpc", 0.2),
        flight("nmpc", 0.1),
        disturbed("lmpc", 0.8, 0.1),
        disturbed("fbl-lmpc", 0.3, 0.1),
        disturbed("nmpc", 0.25, 0.1),
    ]);
    let d = circle(&m).degradation.unwrap();
    assert!(!d.holds);
    // Ratios 2, 1.5, 2.5: the larger of LMPC's and FBL+LMPC's is 0.5 from NMPC's.
    assert!(close(d.largest_gap_pct, 50.0), "{}", d.largest_gap_pct);
}

#[test]
fn without_all_three_disturbed_there_is_no_degradation_verdict() {
    let m = run(vec![
        flight("lmpc", 0.4),
        flight("nmpc", 0.1),
        disturbed("lmpc", 0.8, 0.1),
        disturbed("nmpc", 0.2, 0.1),
    ]);
    let p = circle(&m);
    assert_eq!(p.disturbance.len(), 2);
    assert_eq!(p.degradation, None);
}

#[test]
fn saturation_is_the_worst_torque_of_any_disturbed_flight_per_controller() {
    let sat = |ctrl, u2, u3, u4| TrackingMetrics {
        torque_sat_frac: U234 { u2, u3, u4 },
        ..disturbed(ctrl, 0.1, 0.1)
    };
    let mut helix = sat("nmpc", 0.0, 0.3, 0.0);
    helix.trajectory = "helix".into();
    let undisturbed = TrackingMetrics {
        torque_sat_frac: U234 {
            u2: 0.9,
            u3: 0.9,
            u4: 0.9,
        },
        ..flight("lmpc", 0.1)
    };
    let m = run(vec![
        sat("nmpc", 0.1, 0.0, 0.02),
        helix,
        sat("lmpc", 0.0, 0.0, 0.05),
        undisturbed,
    ]);
    let s = Findings::new(&m, None).saturation;
    let got: Vec<(&str, f64, usize)> = s
        .iter()
        .map(|s| (s.controller.as_str(), s.worst_frac, s.flights))
        .collect();
    assert_eq!(got, [("lmpc", 0.05, 1), ("nmpc", 0.3, 2)]);
}

#[test]
fn diverged_flights_are_listed_tracking_first() {
    let mut m = run(vec![flight("lmpc", 0.1), flight("nmpc", 0.1)]);
    m.tracking[1].diverged = true;
    m.tracking[1].diagnosis = Some("roll beyond π/2".into());
    m.attitude = vec![AttitudeMetrics {
        flight: "attitude/step/lmpc".into(),
        diverged: true,
        ..Default::default()
    }];
    let d = Findings::new(&m, None).diverged;
    assert_eq!(
        d,
        [
            Diverged {
                flight: "tracking/circle/nmpc".into(),
                diagnosis: Some("roll beyond π/2".into())
            },
            Diverged {
                flight: "attitude/step/lmpc".into(),
                diagnosis: None
            }
        ]
    );
}

fn step(experiment: &str, ctrl: &str, rmse: f64, ts_s: f64) -> AttitudeMetrics {
    AttitudeMetrics {
        flight: format!("{experiment}/step/{ctrl}"),
        test: "step".into(),
        controller: ctrl.into(),
        rmse_rad: Rpy {
            roll: rmse,
            pitch: 0.0,
            yaw: 0.0,
        },
        ts_s,
        np: 20,
        nc: 3,
        ..Default::default()
    }
}

const COUPLING: Coupling = Coupling {
    a1: -0.1,
    a3: 0.1,
    a5: 0.0,
    rotor_inertia_kg_m2: 3e-5,
    control_gains: [200.0, 200.0, 100.0],
};

#[test]
fn the_model_gap_pairs_lmpc_and_nmpc_steps_of_one_experiment() {
    let mut m = run(vec![]);
    m.attitude = vec![
        step("a", "lmpc", 0.3, 0.1),
        step("a", "nmpc", 0.2, 0.1),
        step("b", "lmpc", 0.3, 0.1),
        step("c", "nmpc", 0.2, 0.1),
    ];
    let gap = Findings::new(&m, Some(COUPLING))
        .model_gap
        .expect("a pairs");
    assert_eq!(gap.steps.len(), 1);
    assert_eq!(gap.steps[0].experiment, "a");
    assert!(close(gap.steps[0].lmpc_over_nmpc_pct, 50.0));
    assert_eq!(gap.coupling, COUPLING);
    assert_eq!(Findings::new(&m, None).model_gap, None, "no vehicle");
    m.attitude.remove(1);
    assert_eq!(Findings::new(&m, Some(COUPLING)).model_gap, None, "no pair");
}

#[test]
fn an_experiment_is_at_the_thesis_settings_only_if_every_flight_is() {
    let mut m = run(vec![]);
    let mut nmpc = step("fast", "nmpc", 0.1, 0.01);
    nmpc.np = 30;
    m.attitude = vec![
        step("thesis", "lmpc", 0.1, 0.1),
        step("thesis", "nmpc", 0.1, 0.1),
        step("fast", "lmpc", 0.1, 0.01),
        step("fast", "fbl-lmpc", 0.1, 0.01),
        nmpc,
        step("fast", "lmpc", 0.1, 0.01),
    ];
    let s = Findings::new(&m, None).attitude_settings;
    let names: Vec<&str> = s.iter().map(|f| f.experiment.as_str()).collect();
    assert_eq!(names, ["fast", "thesis"]);
    assert!(!s[0].thesis_settings && s[1].thesis_settings);
    let fast: Vec<(u32, Vec<String>)> =
        s[0].groups.iter().map(|(h, w)| (h.np, w.clone())).collect();
    assert_eq!(
        fast,
        [
            (20, vec!["lmpc".to_string(), "fbl-lmpc".to_string()]),
            (30, vec!["nmpc".to_string()])
        ]
    );
    assert_eq!(s[1].groups.len(), 1);
}
