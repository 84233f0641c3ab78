//! Nonlinear MPC of the attitude (thesis §4.2.3; docs/thesis.md, 'NMPC').
//!
//! **Predictor.** The nonlinear attitude model f1 (eq. 3.38, ωr = 0) under a
//! zero-order hold, discretised with one classical RK4 step per sample
//! rather than the thesis's implicit trapezoidal rule. Both are exact on the
//! double-integrator part of the model; RK4 is fourth order on the coupling
//! where the trapezoidal rule is second, and it is explicit, so a prediction
//! step needs no Newton solve and its Jacobian is a plain chain rule. The
//! implicit rule's stability buys nothing here: the model is not stiff (the
//! coupling's eigenvalues are |a|·rate ≲ 3 s⁻¹, h·λ ≤ 0.3 even at Ts = 0.1 s).
//! With `prediction = "rigid-body"` the model is instead the rigid body the
//! full plant integrates, η̇ = T(η)·ω with Euler's equations in the body
//! rates ω, discretised and differentiated the same way ([`Prediction`];
//! docs/controllers.md, 'NMPC on the rigid-body model').
//!
//! **Problem.** Decision variables are the Nc input moves ΔU (after Nc the
//! last input is held to the end of the horizon) and one slack per angle;
//! the cost is eq. 4.51–4.53 with the scale factors s = 1, written as the
//! same quadratic form as the LMPC (the weights of 4.52/4.53 enter squared;
//! Q and R are those squares):
//!
//! ```text
//! J = Σᵢ₌₁..Np (r − yᵢ)ᵀQ(r − yᵢ) + Σⱼ₌₀..Nc−1 ΔuⱼᵀRΔuⱼ + ρ Σₐ sₐ²
//! ```
//!
//! with the torque limits on u and the angle limits soft on every predicted
//! angle, solved lazily, as in [`crate::lmpc`].
//!
//! **Rotor limits and disturbance** (`rotor_limits = "coupled"`,
//! `offset_free = true`; docs/controllers.md): the rows 0 ≤ ωᵢ² ≤ ωmax² on
//! every planned input at the commanded thrust join the torque boxes (they
//! are linear in the inputs, so the QP holds them exactly), and the
//! estimate's angular-acceleration disturbance d is added to the model's
//! φ̈, θ̈, ψ̈ over the whole horizon, which removes the steady offset a
//! constant unmodelled torque leaves (the NMPC has no integrator of its own).
//!
//! **Solver.** SQP in single-shooting (condensed) form: the decision space
//! is only 3·Nc (+3) long, so eliminating the states is cheaper than
//! carrying them. Each iteration rolls the model out along the current
//! iterate, propagates the exact sensitivities ∂xᵢ/∂ΔU (the analytic
//! Jacobians of f1 chained through the four RK4 stages, then forward along
//! the horizon), and solves the Gauss–Newton QP (Hessian 2(SᵀQS + R), the
//! constraints linearised) with clarabel on a sparsity pattern fixed at
//! set-up. It is warm-started from the previous plan shifted by one sample.
//! `mode = "rti"`: one QP per sample (real-time iteration). `mode =
//! "converged"`: iterate until the ∞-norm of the step is below `tolerance`
//! (status `Solved`) or `max_iterations` QPs (status `MaxIterations`, last
//! iterate used). Full steps, no line search: on this mildly nonlinear model
//! Gauss–Newton contracts quickly, and the cap bounds the time. A QP that
//! fails makes the step fall back to the shifted previous plan (status
//! `FellBack`), never to an unfinished iterate.

mod prediction;

pub use prediction::{AttitudeModel, Prediction, RigidBodyModel, rk4_with_jacobians};

use crate::lmpc::within_angle_limits;
use crate::mpc::{
    ANGLE_LIMITS_RAD, ANGLE_ROWS, InputBounds, InputPlan, InputRows, Limits, RotorRows,
    SoftAngleQp, applied_torques, check_settings, disturbance, reference,
};
use crate::qp::SparsePattern;
use crate::{AttitudeController, ControlError, ControlOutput};
use nalgebra::{DMatrix, DVector, DVectorView, Matrix6, Matrix6x3, Vector3, Vector6};
use prediction::rk4_disturbed;
use quadmpc_model::wrap_angle;
use shared_types::scenario::{MpcSettings, NmpcMode, RotorLimits};
use shared_types::{AttitudeCommand, ControllerKind, SolveStatus, StateEstimate, VehicleParams};

/// The Gauss–Newton QP of one SQP iteration and the work space to build it,
/// all sized once.
struct Problem {
    model: Prediction,
    torque_limits: Vector3<f64>,
    /// The boxes on every move, and the rotor rows if `rotor_limits =
    /// "coupled"`.
    input: InputRows,
    rotors: Option<RotorRows>,
    /// The commanded thrust the rotor rows hold over the horizon, N.
    thrust_n: f64,
    /// E·d, the estimate's disturbance held over the horizon, if
    /// `offset_free`.
    e_d: Option<Vector6<f64>>,
    ts: f64,
    np: usize,
    nc: usize,
    q_weights: Vector3<f64>,
    r_weights: Vector3<f64>,
    angle_rows: bool,
    /// The current iterate ΔU.
    moves: DVector<f64>,
    inputs: Vec<Vector3<f64>>,
    states: Vec<Vector6<f64>>,
    jac_x: Vec<Matrix6<f64>>,
    jac_u: Vec<Matrix6x3<f64>>,
    /// ∂x_i/∂Δu_l, one 6×3 block per move l (fixed size: no allocation).
    sens: Vec<Matrix6x3<f64>>,
    /// ∂(predicted angles)/∂ΔU, `3Np × 3Nc`.
    sy: DMatrix<f64>,
    qsy: DMatrix<f64>,
    /// Predicted angles minus `sy·moves`: the affine part of the linearisation.
    y_aff: DVector<f64>,
    /// Angles a candidate plan predicts (linearised).
    y_check: DVector<f64>,
    resid: DVector<f64>,
    q_moves: DVector<f64>,
    p_moves: DMatrix<f64>,
    p: DMatrix<f64>,
    a: DMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
}

impl Problem {
    fn new(settings: &MpcSettings, limits: &Limits, vehicle: &VehicleParams) -> Self {
        let (np, nc) = (settings.np as usize, settings.nc as usize);
        let angle_rows = settings.angle_limits;
        let ns = if angle_rows { 3 } else { 0 };
        let n = 3 * nc + ns;
        let rotors = (settings.rotor_limits == RotorLimits::Coupled).then_some(limits.rotors);
        let input = InputRows {
            boxes: true,
            coupled: rotors.map(|r| r.torque),
        };
        let m_in = input.count(nc);
        let m = m_in + if angle_rows { 6 * np } else { 0 };

        // The constant entries of A and P; the rest is filled by `linearise`.
        let mut a = DMatrix::zeros(m, n);
        input.fill(&mut a, nc);
        if angle_rows {
            let o = m_in;
            for i in 0..3 * np {
                a[(o + i, 3 * nc + i % 3)] = -1.0;
                a[(o + 3 * np + i, 3 * nc + i % 3)] = -1.0;
            }
        }
        let mut p = DMatrix::zeros(n, n);
        for ax in 0..ns {
            p[(3 * nc + ax, 3 * nc + ax)] = 2.0 * settings.slack_weight;
        }
        Self {
            model: Prediction::new(settings.prediction, vehicle),
            torque_limits: limits.torque,
            input,
            rotors,
            thrust_n: 0.0,
            e_d: None,
            ts: settings.ts_s,
            np,
            nc,
            q_weights: Vector3::from(settings.q),
            r_weights: Vector3::from(settings.r),
            angle_rows,
            moves: DVector::zeros(3 * nc),
            inputs: vec![Vector3::zeros(); np],
            states: vec![Vector6::zeros(); np + 1],
            jac_x: vec![Matrix6::zeros(); np],
            jac_u: vec![Matrix6x3::zeros(); np],
            sens: vec![Matrix6x3::zeros(); nc],
            sy: DMatrix::zeros(3 * np, 3 * nc),
            qsy: DMatrix::zeros(3 * np, 3 * nc),
            y_aff: DVector::zeros(3 * np),
            y_check: DVector::zeros(3 * np),
            resid: DVector::zeros(3 * np),
            q_moves: DVector::zeros(3 * nc),
            p_moves: DMatrix::zeros(3 * nc, 3 * nc),
            p,
            a,
            q: vec![0.0; n],
            b: vec![0.0; m],
        }
    }

    /// Every entry of P that can ever be nonzero: the moves block is dense.
    fn p_pattern(&self) -> SparsePattern {
        let nc3 = 3 * self.nc;
        let n = self.p.nrows();
        SparsePattern::from_mask(n, n, |r, c| r <= c && (c < nc3 || r == c))
    }

    /// Input rows: the boxes (6Nc), then the rotors (8Nc, if any).
    fn input_rows(&self) -> usize {
        self.input.count(self.nc)
    }

    /// Every entry of A that can ever be nonzero.
    fn a_pattern(&self) -> SparsePattern {
        let (nc3, np3) = (3 * self.nc, 3 * self.np);
        let m_in = self.input_rows();
        SparsePattern::from_mask(self.a.nrows(), self.a.ncols(), |row, col| {
            if row < 2 * nc3 {
                // Input rows: Σₗ≤ⱼ Δuₗ per axis.
                let (j, ax) = ((row % nc3) / 3, row % 3);
                return col < nc3 && col % 3 == ax && col / 3 <= j;
            }
            if row < m_in {
                // Rotor rows: G·Σₗ≤ⱼ Δuₗ, constant (set in `new`).
                return self.a[(row, col)] != 0.0;
            }
            let r = row - m_in;
            // The angle at step i + 1 depends on the moves l ≤ i of every
            // axis (the coupling), and on its own slack.
            let (i, ax) = ((r % np3) / 3, r % 3);
            if col >= nc3 {
                col == nc3 + ax
            } else {
                col / 3 <= i
            }
        })
    }

    /// Rolls the model out from `x0` along `self.moves` and fills P, q, A, b
    /// of the Gauss–Newton QP at that iterate.
    fn linearise(&mut self, x0: &Vector6<f64>, u_prev: &Vector3<f64>, r: &Vector3<f64>) {
        let (np, nc) = (self.np, self.nc);
        let (nc3, np3) = (3 * nc, 3 * np);
        let mut u = *u_prev;
        for j in 0..np {
            if j < nc {
                u += self.moves.fixed_rows::<3>(3 * j);
            }
            self.inputs[j] = u;
        }
        self.states[0] = *x0;
        for i in 0..np {
            let (x, jx, ju) = rk4_disturbed(
                &self.model,
                &self.states[i],
                &self.inputs[i],
                self.e_d.as_ref(),
                self.ts,
            );
            self.states[i + 1] = x;
            self.jac_x[i] = jx;
            self.jac_u[i] = ju;
        }
        // S_{i+1} = A_i S_i + B_i E_i, E_i = [I … I 0 …] (moves l ≤ i). A
        // move l > i has not happened by step i: its block, and its entries
        // of S (zero since set-up), stay zero.
        self.sens.fill(Matrix6x3::zeros());
        for i in 0..np {
            for (l, block) in self.sens.iter_mut().enumerate().take(i + 1) {
                *block = self.jac_x[i] * *block + self.jac_u[i];
                for (k, &row) in ANGLE_ROWS.iter().enumerate() {
                    for c in 0..3 {
                        self.sy[(3 * i + k, 3 * l + c)] = block[(row, c)];
                    }
                }
            }
            for (k, &row) in ANGLE_ROWS.iter().enumerate() {
                self.y_aff[3 * i + k] = self.states[i + 1][row];
            }
        }
        self.y_aff.gemv(-1.0, &self.sy, &self.moves, 1.0);

        // Cost: Σ (y_aff + S ΔU − r)ᵀQ(…) + ΔUᵀRΔU, times 2 for the ½ of the QP.
        for i in 0..np3 {
            self.resid[i] = self.q_weights[i % 3] * (self.y_aff[i] - r[i % 3]);
        }
        // Q·S column by column (contiguous), not row by row.
        for (q_col, s_col) in self.qsy.column_iter_mut().zip(self.sy.column_iter()) {
            for (i, (q, s)) in q_col.into_iter().zip(s_col.iter()).enumerate() {
                *q = s * self.q_weights[i % 3];
            }
        }
        self.q_moves.gemv_tr(2.0, &self.sy, &self.resid, 0.0);
        self.p_moves.gemm_tr(2.0, &self.sy, &self.qsy, 0.0);
        for k in 0..nc3 {
            self.p_moves[(k, k)] += 2.0 * self.r_weights[k % 3];
        }
        self.p.view_mut((0, 0), (nc3, nc3)).copy_from(&self.p_moves);
        self.q[..nc3].copy_from_slice(self.q_moves.as_slice());

        let mut bounds = InputBounds::boxes(-self.torque_limits, self.torque_limits);
        if let Some(rot) = &self.rotors {
            (bounds.coupled_lower, bounds.coupled_upper) = rot.bounds(self.thrust_n);
        }
        let o = self.input.write_b(&mut self.b, nc, u_prev, &bounds);
        // The angle rows of A (±S) are written only when the full QP is
        // needed (`angle_rows_of_a`): the relaxed QP answers most iterates.
        if self.angle_rows {
            for i in 0..np3 {
                let lim = ANGLE_LIMITS_RAD[i % 3];
                self.b[o + i] = lim - self.y_aff[i];
                self.b[o + np3 + i] = lim + self.y_aff[i];
            }
        }
    }
}

/// The angle rows of A at this iterate, +S then −S from row `first` on
/// (the input and rotor rows above them do not change).
fn angle_rows_of_a<'m>(
    a: &'m mut DMatrix<f64>,
    sy: &DMatrix<f64>,
    first: usize,
) -> &'m DMatrix<f64> {
    let shape = sy.shape();
    a.view_mut((first, 0), shape).copy_from(sy);
    a.view_mut((first + shape.0, 0), shape)
        .zip_apply(sy, |lower, s| *lower = -s);
    a
}

/// NMPC of the attitude; see the module documentation.
pub struct Nmpc {
    problem: Problem,
    qp: SoftAngleQp,
    plan: InputPlan,
    limits: Limits,
    offset_free: bool,
    mode: NmpcMode,
    max_iterations: u32,
    tolerance: f64,
}

impl Nmpc {
    pub fn new(settings: &MpcSettings, vehicle: &VehicleParams) -> Result<Self, ControlError> {
        check_settings(settings)?;
        let limits = Limits::new(vehicle);
        let mut problem = Problem::new(settings, &limits, vehicle);
        // Set the QP up (and let clarabel equilibrate it) on the data at rest.
        problem.linearise(&Vector6::zeros(), &Vector3::zeros(), &Vector3::zeros());
        if problem.angle_rows {
            let first = problem.input_rows();
            angle_rows_of_a(&mut problem.a, &problem.sy, first);
        }
        let qp = SoftAngleQp::new(
            &problem.p,
            problem.p_pattern(),
            &problem.q,
            &problem.a,
            problem.a_pattern(),
            &problem.b,
            3 * problem.nc,
            problem.input_rows(),
            problem.angle_rows,
        )?;
        Ok(Self {
            qp,
            plan: InputPlan::new(problem.nc),
            problem,
            limits,
            offset_free: settings.offset_free,
            mode: settings.mode,
            max_iterations: settings.max_iterations,
            tolerance: settings.tolerance,
        })
    }

    /// One SQP iteration at the current iterate: `None` if the QP failed,
    /// else the ∞-norm of the step it took.
    fn iterate(
        &mut self,
        x0: &Vector6<f64>,
        u_prev: &Vector3<f64>,
        r: &Vector3<f64>,
    ) -> Option<f64> {
        let pb = &mut self.problem;
        pb.linearise(x0, u_prev, r);
        let first_angle_row = pb.input_rows();
        let (sy, y_aff, y, a) = (&pb.sy, &pb.y_aff, &mut pb.y_check, &mut pb.a);
        let angles_ok = |moves: &[f64]| {
            y.copy_from(y_aff);
            y.gemv(1.0, sy, &DVectorView::from_slice(moves, moves.len()), 1.0);
            within_angle_limits(y.as_slice())
        };
        let full_a = move || {
            let a = a; // moved, not reborrowed: the A returned outlives the closure
            Some(angle_rows_of_a(a, sy, first_angle_row))
        };
        self.qp
            .solve(Some(&pb.p), full_a, &pb.q, &pb.b, angles_ok)?;
        let z = self.qp.moves();
        let step = z
            .iter()
            .zip(pb.moves.iter())
            .fold(0.0_f64, |acc, (new, old)| acc.max((new - old).abs()));
        pb.moves.copy_from_slice(z);
        Some(step)
    }

    /// The attitude states `x(k+1..k+Np)` predicted at the last iterate.
    pub fn predicted_states(&self) -> &[Vector6<f64>] {
        &self.problem.states[1..]
    }
}

impl AttitudeController for Nmpc {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Nmpc
    }

    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput {
        let mut x0 = self.problem.model.state(est);
        let u_prev = applied_torques(est);
        let mut r = reference(cmd);
        // Yaw is a heading the model does not depend on: predict it from
        // the current one as 0 and aim the short way round (as the LMPC).
        r[2] = wrap_angle(r[2] - x0[ANGLE_ROWS[2]]);
        x0[ANGLE_ROWS[2]] = 0.0;
        self.problem.thrust_n = self.limits.thrust(cmd);
        if self.offset_free {
            self.problem.e_d = Some(self.problem.model.disturbance(&x0, &disturbance(est)));
        }
        self.plan.shift();
        self.plan
            .moves_from(&u_prev, self.problem.moves.as_mut_slice());
        let cap = match self.mode {
            NmpcMode::Rti => 1,
            NmpcMode::Converged => self.max_iterations,
        };
        let mut status = SolveStatus::MaxIterations;
        let mut iterations = 0;
        while iterations < cap {
            iterations += 1;
            match self.iterate(&x0, &u_prev, &r) {
                None => {
                    let u = self.plan.first().unwrap_or(u_prev);
                    return self
                        .limits
                        .output(cmd, &u, SolveStatus::FellBack, iterations);
                }
                Some(step) if self.mode == NmpcMode::Rti || step < self.tolerance => {
                    status = SolveStatus::Solved;
                    break;
                }
                Some(_) => {}
            }
        }
        let moves = &self.problem.moves;
        self.plan.store(&u_prev, moves.as_slice());
        let u = u_prev + moves.fixed_rows::<3>(0);
        self.limits.output(cmd, &u, status, iterations)
    }
    fn qp_solves(&self) -> crate::qp::QpSolves {
        self.qp.solves()
    }
}
