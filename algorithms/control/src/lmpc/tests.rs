use super::*;
use quadmpc_model::{Plant, attitude_jacobians};
use shared_types::scenario::PlantModel;
use shared_types::scenario::RotorLimits;

const BOXES: InputRows = InputRows {
    boxes: true,
    coupled: None,
};

fn hover_mpc(s: &MpcSettings, split: bool) -> VelocityFormMpc {
    let (a, b) = hover_linearisation(&AttitudeCoefficients::new(&VehicleParams::default()));
    VelocityFormMpc::build((&a, &b, None), s, s.r, BOXES, split).unwrap()
}

#[test]
fn the_hover_qp_splits_by_axis_and_a_coupled_model_does_not() {
    let s = MpcSettings::default();
    assert_eq!(hover_mpc(&s, true).qp_blocks(), 3);
    assert_eq!(hover_mpc(&s, false).qp_blocks(), 1);
    // Linearised while spinning: φ̈ depends on θ̇ and ψ̇ (a1 θ̇ψ̇), etc.
    let c = AttitudeCoefficients::new(&VehicleParams::default());
    let x = Vector6::new(0.1, 2.0, -0.1, 1.5, 0.3, -3.0);
    let (a, b) = attitude_jacobians(&c, &x, &Vector3::zeros());
    let coupled = VelocityFormMpc::new((&a, &b, None), &s, s.r, BOXES).unwrap();
    assert_eq!(coupled.qp_blocks(), 1);
}

/// The exact optimum of the whole QP last solved: the KKT system of the
/// rows the solver's answer has (nearly) active, if that active set is
/// the optimal one (feasible, multipliers ≥ 0).
fn exact_optimum(mpc: &VelocityFormMpc) -> Option<DVector<f64>> {
    let (p, am) = &mpc.whole;
    let (n, nm) = (p.ncols(), mpc.moves.len());
    // The answer's slacks: the least that keep its angles (ρs² is all they cost).
    let mut z = DVector::zeros(n);
    z.rows_mut(0, nm).copy_from_slice(&mpc.moves);
    let y = &mpc.fx + &mpc.phi * z.rows(0, nm);
    for (i, v) in y.iter().enumerate() {
        if n > nm {
            let s = &mut z[nm + i % 3];
            *s = s.max(v.abs() - ANGLE_LIMITS_RAD[i % 3]);
        }
    }
    let b = DVector::from_column_slice(&mpc.b);
    let slack = &b - am * &z;
    // The answer is only near its optimum: try widening active sets.
    [1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3]
        .into_iter()
        .find_map(|tol| {
            let act: Vec<usize> = (0..am.nrows()).filter(|&i| slack[i] < tol).collect();
            let k = act.len();
            let mut kkt = DMatrix::zeros(n + k, n + k);
            kkt.view_mut((0, 0), (n, n)).copy_from(p);
            let mut rhs = DVector::zeros(n + k);
            for i in 0..n {
                rhs[i] = -mpc.q[i];
            }
            for (j, &r) in act.iter().enumerate() {
                for c in 0..n {
                    kkt[(n + j, c)] = am[(r, c)];
                    kkt[(c, n + j)] = am[(r, c)];
                }
                rhs[n + j] = b[r];
            }
            let sol = kkt.lu().solve(&rhs)?;
            let exact = sol.rows(0, n).into_owned();
            let feasible = (am * &exact - &b).iter().all(|&v| v <= 1e-9);
            let dual = sol.rows(n, k).iter().all(|&l| l >= 0.0);
            (feasible && dual).then_some(exact)
        })
}

/// How far the split QP's first move is from the exact optimum, and
/// from the coupled QP's, over a flight.
#[derive(Debug, Default)]
struct Agreement {
    /// Steps where a limit was active.
    active: usize,
    /// Of those, steps whose exact optimum was found.
    exact: usize,
    /// Largest |split − exact|, N·m.
    split_to_exact: f64,
    /// Largest |split − coupled| over the active steps, N·m.
    split_to_coupled: f64,
    /// QPs of either MPC that clarabel answered.
    clarabel: u64,
}

/// Flies `reference` on the thesis plant with the coupled QP and asks
/// the split one the same question at every step.
fn split_vs_coupled(s: &MpcSettings, reference: Vector3<f64>) -> Agreement {
    let v = VehicleParams::default();
    let (mut coupled, mut split) = (hover_mpc(s, false), hover_mpc(s, true));
    let limits = Limits::new(&v);
    let bounds = InputBounds::boxes(-limits.torque, limits.torque);
    let mut plant = Plant::new(PlantModel::Thesis, &v, 0.001, true);
    let mut applied = Vector3::zeros();
    let mut out = Agreement::default();
    for tick in 0..300 {
        let st = plant.state();
        let x = Vector6::new(
            st.attitude[0],
            st.euler_rates[0],
            st.attitude[1],
            st.euler_rates[1],
            st.attitude[2],
            st.euler_rates[2],
        );
        let inputs = (&applied, &Vector3::zeros());
        let (u, status, iterations) = coupled.step(tick, &x, inputs, &reference, &bounds);
        let (u_split, status_split, _) = split.step(tick, &x, inputs, &reference, &bounds);
        assert_eq!(
            (status, status_split),
            (SolveStatus::Solved, SolveStatus::Solved)
        );
        if iterations > 0 {
            out.active += 1;
            out.split_to_coupled = out.split_to_coupled.max((u - u_split).amax());
            if let Some(z) = exact_optimum(&coupled) {
                out.exact += 1;
                let exact_u = applied + z.fixed_rows::<3>(0);
                out.split_to_exact = out.split_to_exact.max((u_split - exact_u).amax());
            }
        }
        let a = plant.advance([v.weight_n(), u[0], u[1], u[2]], s.ts_s);
        applied = Vector3::new(a[1], a[2], a[3]);
    }
    out.clarabel = (coupled.qp_solves() + split.qp_solves()).interior_point;
    out
}

#[test]
fn split_and_coupled_qps_give_the_same_first_move_under_active_limits() {
    let tracking = MpcSettings::default();
    let thesis = MpcSettings {
        ts_s: 0.1,
        np: 20,
        nc: 3,
        ..MpcSettings::default()
    };
    // A 1 rad step saturates the torques; 2 rad (roll, pitch) and 4 rad
    // (yaw) lie beyond the angle limits, so the soft angle rows bind at
    // every step. The active-set method answers every one of those QPs
    // (clarabel, with its 1e-8 tolerances, left the first move up to
    // 1.5e-4 N·m from the exact optimum); split and coupled then agree
    // to rounding, and with the exact optimum where the test's own KKT
    // solve finds it.
    for s in [&tracking, &thesis] {
        let a = split_vs_coupled(s, Vector3::new(1.0, 1.0, 1.0));
        assert!(a.active >= 5 && a.exact == a.active, "{a:?}");
        assert!(a.split_to_exact <= 1e-9, "{a:?}");
        assert!(a.split_to_coupled <= 1e-9, "{a:?}");
        assert_eq!(a.clarabel, 0, "every QP was the active set's: {a:?}");
        let a = split_vs_coupled(s, Vector3::new(2.0, -2.0, 4.0));
        assert!(a.active >= 250 && a.exact >= 1, "{a:?}");
        assert!(a.split_to_exact <= 1e-9, "{a:?}");
        assert!(a.split_to_coupled <= 1e-9, "{a:?}");
        assert_eq!(a.clarabel, 0, "every QP was the active set's: {a:?}");
    }
}

#[test]
fn coupled_rotor_limits_make_one_qp_of_the_three_axes() {
    let s = MpcSettings {
        rotor_limits: RotorLimits::Coupled,
        ..MpcSettings::default()
    };
    let lmpc = Lmpc::new(&s, &VehicleParams::default()).unwrap();
    assert_eq!(lmpc.mpc.qp_blocks(), 1);
}

/// The free response with a disturbance is the rollout of
/// x(k+1) = Ad x + Bd u + Bdd d with u and d held: from the model's own
/// x(k−1) (first step) and after a change of d (second step).
#[test]
fn the_disturbance_enters_the_prediction_as_a_held_input() {
    let s = MpcSettings::default();
    let c = AttitudeCoefficients::new(&VehicleParams::default());
    let (a, b) = hover_linearisation(&c);
    let e = disturbance_input();
    let rows = InputRows::default();
    let mut mpc = VelocityFormMpc::new((&a, &b, Some(&e)), &s, s.r, rows).unwrap();
    let dense = |m: &[f64], cols| DMatrix::from_column_slice(6, cols, m);
    let (ad, bd) = discretise_zoh(&dense(a.as_slice(), 6), &dense(b.as_slice(), 3), s.ts_s);
    let (_, bdd) = discretise_zoh(&dense(a.as_slice(), 6), &dense(e.as_slice(), 3), s.ts_s);
    let u = Vector3::new(0.2, -0.1, 0.05);
    let x0 = Vector6::new(0.1, 0.5, -0.2, 0.3, 0.0, -0.4);
    let r = Vector3::zeros();
    let mut x = DVector::from_column_slice(x0.as_slice());
    for (tick, d) in [Vector3::new(3.0, -1.0, 0.5), Vector3::new(-2.0, 4.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let xk = Vector6::from_column_slice(x.as_slice());
        mpc.predict(tick as u64, &xk, (&u, &d), &r);
        let (dd, ud) = (
            DVector::from_column_slice(d.as_slice()),
            DVector::from_column_slice(u.as_slice()),
        );
        let mut xi = x.clone();
        for i in 0..s.np as usize {
            xi = &ad * &xi + &bd * &ud + &bdd * &dd;
            for (k, &row) in ANGLE_ROWS.iter().enumerate() {
                // Yaw is predicted from the current heading as 0.
                let want = xi[row] - if k == 2 { x[row] } else { 0.0 };
                let got = mpc.fx[3 * i + k];
                assert!(
                    (got - want).abs() < 1e-9,
                    "tick {tick}, step {i}, axis {k}: {got} vs {want}"
                );
            }
        }
        x = &ad * &x + &bd * &ud + &bdd * &dd;
    }
}
