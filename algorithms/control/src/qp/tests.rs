use super::*;

const TOL: f64 = 1e-6;

fn box_qp() -> (DMatrix<f64>, DMatrix<f64>) {
    // min ½(3z0² + 2z1²) + q'z s.t. −1 ≤ z ≤ 1 (as four rows).
    let p = DMatrix::from_row_slice(2, 2, &[3.0, 0.0, 0.0, 2.0]);
    let a = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]);
    (p, a)
}

#[test]
fn solves_a_box_qp_and_follows_updates_of_q_and_b() {
    let (p, a) = box_qp();
    let pp = SparsePattern::upper_nonzeros_of(&p);
    let ap = SparsePattern::nonzeros_of(&a);
    let mut qp = Qp::new(&p, pp, &[-1.5, 10.0], &a, ap, &[1.0; 4]).unwrap();
    assert!(qp.solve().solved);
    // Unconstrained optimum (0.5, −5): z1 sits on its lower bound.
    assert!((qp.z()[0] - 0.5).abs() < TOL);
    assert!((qp.z()[1] + 1.0).abs() < TOL);
    // Unconstrained (2, −0.5); now z0 ≤ 1.5 and z1 ≥ −0.25 bind.
    qp.set_q(&[-6.0, 1.0]);
    qp.set_b(&[1.5, 2.0, 2.0, 0.25]);
    assert!(qp.solve().solved);
    assert!((qp.z()[0] - 1.5).abs() < TOL);
    assert!((qp.z()[1] + 0.25).abs() < TOL);
}

#[test]
fn a_feasible_unconstrained_optimum_is_the_answer_without_clarabel() {
    let (p, a) = box_qp();
    let pp = SparsePattern::upper_nonzeros_of(&p);
    let ap = SparsePattern::nonzeros_of(&a);
    // Unconstrained optimum (0.5, −0.25), inside the box.
    let mut qp = Qp::new(&p, pp, &[-1.5, 0.5], &a, ap, &[1.0; 4]).unwrap();
    let out = qp.solve();
    assert_eq!((out.solved, out.iterations), (true, 0));
    assert_eq!(out.method, QpMethod::Unconstrained);
    assert!((qp.z()[0] - 0.5).abs() < 1e-15 && (qp.z()[1] + 0.25).abs() < 1e-15);
    // z0 ≤ 0.2 now binds: one row added by the active-set method, exact.
    qp.set_b(&[0.2, 1.0, 1.0, 1.0]);
    let out = qp.solve();
    assert_eq!(
        out,
        QpOutcome {
            solved: true,
            iterations: 1,
            method: QpMethod::ActiveSet
        }
    );
    assert!((qp.z()[0] - 0.2).abs() < 1e-15 && (qp.z()[1] + 0.25).abs() < 1e-15);
    assert_eq!(
        qp.solves(),
        QpSolves {
            unconstrained: 1,
            active_set: 1,
            interior_point: 0
        }
    );
}

/// clarabel's answer to the same QP, set up from scratch.
fn clarabel_answer(p: &DMatrix<f64>, q: &[f64], a: &DMatrix<f64>, b: &[f64]) -> Vec<f64> {
    let pu = SparsePattern::upper_nonzeros_of(p).csc(p);
    let ac = SparsePattern::nonzeros_of(a).csc(a);
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-11,
        tol_gap_rel: 1e-11,
        tol_feas: 1e-11,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(a.nrows())];
    let mut s = DefaultSolver::new(&pu, q, &ac, b, &cones, settings).unwrap();
    s.solve();
    assert_eq!(s.solution.status, SolverStatus::Solved);
    s.solution.x.clone()
}

#[test]
fn the_active_set_answers_random_qps_as_clarabel_does() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut normal = |r: usize, c: usize| {
        DMatrix::from_fn(r, c, |_, _| -> f64 { StandardNormal.sample(&mut rng) })
    };
    let (mut by_active_set, mut trials, mut fallbacks) = (0, 0, 0);
    for n in 2..9 {
        for m in [1, 3, 8, 16, 30] {
            for _ in 0..6 {
                let f = normal(n, n);
                let p = f.transpose() * &f + DMatrix::identity(n, n) * 0.1;
                let a = normal(m, n);
                // Feasible by construction: z0 keeps every row.
                let z0 = normal(n, 1);
                let slack = normal(m, 1).abs();
                let b: Vec<f64> = (&a * &z0 + slack).iter().copied().collect();
                let q: Vec<f64> = (normal(n, 1) * 5.0).iter().copied().collect();
                let mut qp = Qp::new(
                    &p,
                    SparsePattern::upper_nonzeros_of(&p),
                    &q,
                    &a,
                    SparsePattern::nonzeros_of(&a),
                    &b,
                )
                .unwrap();
                let out = qp.solve();
                assert!(out.solved, "n {n} m {m}: {out:?}");
                assert_eq!(qp.solves().by(out.method), 1);
                fallbacks += qp.solves().interior_point;
                trials += 1;
                if out.method == QpMethod::ActiveSet {
                    by_active_set += 1;
                    let reference = clarabel_answer(&p, &q, &a, &b);
                    for (x, y) in qp.z().iter().zip(&reference) {
                        assert!((x - y).abs() < 1e-6, "n {n} m {m}: {x} vs {y}");
                    }
                }
            }
        }
    }
    // Every QP whose free optimum breaks a row is the active set's.
    assert_eq!(fallbacks, 0);
    assert!(
        by_active_set >= trials * 3 / 4,
        "{by_active_set} of {trials}"
    );
}

#[test]
fn follows_updates_of_p_and_a_on_a_fixed_pattern() {
    let (p, a) = box_qp();
    // Keep every entry, so values that start at zero can change.
    let pp = SparsePattern::from_mask(2, 2, |r, c| r <= c);
    let ap = SparsePattern::from_mask(4, 2, |_, _| true);
    let mut qp = Qp::new(&p, pp, &[-1.0, -1.0], &a, ap, &[10.0; 4]).unwrap();
    let p2 = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
    qp.set_p(&p2);
    assert!(qp.solve().solved);
    // (P2)⁻¹·[1, 1] = [1/3, 1/3].
    assert!((qp.z()[0] - 1.0 / 3.0).abs() < TOL);
    // z0 + z1 ≤ 0.2 through a changed first row.
    let mut a2 = a.clone();
    a2[(0, 1)] = 1.0;
    qp.set_a(&a2);
    qp.set_b(&[0.2, 10.0, 10.0, 10.0]);
    assert!(qp.solve().solved);
    assert!((qp.z()[0] + qp.z()[1] - 0.2).abs() < TOL);
}

#[test]
fn a_leading_block_is_the_qp_of_the_smaller_matrices() {
    // Full: three variables, six rows; its leading block: two and four.
    let p = DMatrix::from_row_slice(3, 3, &[3.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 5.0]);
    let mut a = DMatrix::zeros(6, 3);
    a.view_mut((0, 0), (4, 2)).copy_from(&box_qp().1);
    a[(4, 2)] = 1.0;
    a[(5, 0)] = 1.0;
    let (q, b) = ([-5.0, 1.0, 0.0], [0.5, 1.0, 1.0, 1.0, 9.0, 9.0]);
    let full_p = SparsePattern::upper_nonzeros_of(&p);
    let full_a = SparsePattern::nonzeros_of(&a);
    let mut block = Qp::new(
        &p,
        full_p.leading_block(2, 2),
        &q,
        &a,
        full_a.leading_block(4, 2),
        &b,
    )
    .unwrap();
    let small_p = p.view((0, 0), (2, 2)).into_owned();
    let small_a = a.view((0, 0), (4, 2)).into_owned();
    let mut small = Qp::new(
        &small_p,
        SparsePattern::upper_nonzeros_of(&small_p),
        &q[..2],
        &small_a,
        SparsePattern::nonzeros_of(&small_a),
        &b[..4],
    )
    .unwrap();
    assert!(block.solve().solved && small.solve().solved);
    assert_eq!(block.z().len(), 2);
    for (x, y) in block.z().iter().zip(small.z()) {
        assert!((x - y).abs() < 1e-9);
    }
}

#[test]
fn an_infeasible_qp_is_not_reported_solved() {
    let (p, a) = box_qp();
    let pp = SparsePattern::upper_nonzeros_of(&p);
    let ap = SparsePattern::nonzeros_of(&a);
    // z0 ≤ −1 and −z0 ≤ −1 (z0 ≥ 1).
    let mut qp = Qp::new(&p, pp, &[0.0, 0.0], &a, ap, &[-1.0, 1.0, -1.0, 1.0]).unwrap();
    assert!(!qp.solve().solved);
}

#[test]
fn a_qp_without_constraints_is_solved_directly() {
    let p = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
    let pp = SparsePattern::upper_nonzeros_of(&p);
    let a = DMatrix::zeros(0, 2);
    let ap = SparsePattern::nonzeros_of(&a);
    let mut qp = Qp::new(&p, pp, &[1.0, -2.0], &a, ap, &[]).unwrap();
    assert!(qp.solve().solved);
    let z = nalgebra::DVector::from_column_slice(qp.z());
    let grad = &p * &z + nalgebra::DVector::from_column_slice(&[1.0, -2.0]);
    assert!(grad.norm() < 1e-12);
}
