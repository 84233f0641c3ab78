//! Linear MPC of the attitude (thesis §4.2.1; docs/thesis.md, 'LMPC').
//!
//! The attitude model linearised at hover is three double integrators with
//! gains 1/I; it is discretised exactly (zero-order hold, any Ts) and
//! augmented with the input move as Wang (2009) / eq. 4.8 do, in the
//! *velocity form*: state `[Δx(k); y(k)]` with Δx(k) = x(k) − x(k−1), input
//! Δu(k). That form is what makes the controller offset-free: a constant
//! disturbance acting on the state cancels in Δx, and the integrator on y
//! removes what is left, without a disturbance model. x(k−1) is the estimate
//! this controller saw on the previous tick; when it did not see tick k−1
//! (first step, after a swap) x(k−1) is taken from the model itself,
//! x(k−1) = Ad⁻¹(x(k) − Bd u(k−1)), so the controller starts bumpless.
//!
//! Over Np steps with Nc moves (moves after Nc are zero: the last input is
//! held) the prediction is condensed to `Y = F x_a + Φ ΔU` and the QP is
//!
//! ```text
//! min  Σᵢ₌₁..Np eᵢᵀQ eᵢ + Σⱼ₌₀..Nc−1 Δuⱼᵀ R Δuⱼ + ρ Σₐ sₐ²
//! s.t. u_min ≤ u(k−1) + Σₗ≤ⱼ Δuₗ ≤ u_max            (j < Nc)
//!      −y_max − sₐ ≤ yₐ(k+i) ≤ y_max + sₐ             (i = 1..Np, soft angle limits)
//! ```
//!
//! with one slack per axis (ρ = `slack_weight`). The penalty is quadratic
//! only: a linear term would make it exact but costs the interior-point
//! method many iterations at ρ = 10⁴; the quadratic one lets an active limit
//! be exceeded by about multiplier/2ρ, milliradians here. The angle rows are
//! solved lazily (`crate::mpc::SoftAngleQp`): only a plan that would break
//! a limit pays for them. Every matrix is built once; per step only q and b
//! change, both affine in (x_a, u(k−1), r) through matrices also built once.
//!
//! When the QP separates by axis (P and every constraint row involve the
//! moves and slack of one axis only, as they do for a model, weights and
//! limits that are all per axis: the hover linearisation, the FBL double
//! integrators) it is solved as three QPs of one axis each, with the same
//! optimum: an axis without an active limit then answers with its
//! unconstrained optimum, and only a saturated axis goes to clarabel, with
//! a third of the variables. Whether it separates is read from P and the
//! constraint matrix; a coupled model keeps the one QP, and so do the
//! rotor rows of `rotor_limits = "coupled"` (docs/controllers.md): each
//! rotor's speed depends on two torques, so one QP over all three axes.
//!
//! `offset_free`: a disturbance d held over the horizon enters as
//! x(k+1) = Ad x + Bd u + Bdd d (`VelocityFormMpc::predict` says what that is
//! in the velocity form).

use crate::mpc::{
    ANGLE_LIMITS_RAD, ANGLE_ROWS, InputPlan, Limits, SoftAngleQp, applied_torques, attitude_state,
    check_settings, disturbance, disturbance_input, reference,
};
pub(crate) use crate::mpc::{InputBounds, InputRows};
use crate::qp::{QpSolves, SparsePattern};
use crate::{AttitudeController, ControlError, ControlOutput};
use nalgebra::{DMatrix, DVector, Matrix4x3, Matrix6, Matrix6x3, Vector3, Vector6};
use quadmpc_model::{AttitudeCoefficients, discretise_zoh, hover_linearisation, wrap_angle};
use shared_types::scenario::{MpcSettings, RotorLimits};
use shared_types::{AttitudeCommand, ControllerKind, SolveStatus, StateEstimate, VehicleParams};

/// Augmented state size: Δx (6) and y (3).
const NA: usize = 9;

/// The prediction's response to a disturbance input held over the horizon.
struct Disturbance {
    /// Its discrete input matrix.
    bdd: Matrix6x3<f64>,
    /// Free response of the angles to a change Δd at this sample, `3Np × 3`.
    phi_d: DMatrix<f64>,
    /// Its share of q, `3Nc × 3`.
    kd: DMatrix<f64>,
}

/// The condensed velocity-form MPC of a linear 6-state, 3-input model whose
/// outputs are the three angles: the QP behind both [`Lmpc`] and the
/// FBL+LMPC (which runs it on the double integrator in the virtual input).
pub(crate) struct VelocityFormMpc {
    nc: usize,
    ad_inv: Matrix6<f64>,
    bd: Matrix6x3<f64>,
    /// Free response of the angles over the horizon, `3Np × 9`.
    f_angles: DMatrix<f64>,
    /// Forced response of the angles to the moves, `3Np × 3Nc`.
    phi: DMatrix<f64>,
    /// q of the moves = `kx·x_a + kr·r`.
    kx: DMatrix<f64>,
    kr: DMatrix<f64>,
    input_rows: InputRows,
    disturbance: Option<Disturbance>,
    angle_rows: bool,
    /// The whole QP, or one block per axis when it separates.
    blocks: Vec<QpBlock>,
    plan: InputPlan,
    /// `(tick, x, d)` of the last step.
    last: Option<(u64, Vector6<f64>, Vector3<f64>)>,
    xa: DVector<f64>,
    fx: DVector<f64>,
    q_moves: DVector<f64>,
    r_buf: DVector<f64>,
    /// q and b of the whole QP.
    q: Vec<f64>,
    b: Vec<f64>,
    /// The moves `[Δu₀; Δu₁; …]` gathered from the blocks.
    moves: Vec<f64>,
    /// ΦᵀQ̄Φ, the part of the moves' Hessian that R does not change.
    h_tracking: DMatrix<f64>,
    /// P and A of the whole QP (the blocks' are cut from them).
    whole: (DMatrix<f64>, DMatrix<f64>),
}

/// A block of the whole QP (variables: moves, then slacks; rows: input
/// rows, then angle rows), solved as a QP of its own.
struct QpBlock {
    /// Its variables' indices in the whole QP, its moves first.
    vars: Vec<usize>,
    /// Its constraint rows' indices in the whole QP.
    rows: Vec<usize>,
    /// The stacked predicted angles (rows of F and Φ) its angle rows limit.
    outputs: Vec<usize>,
    qp: SoftAngleQp,
    /// Its P and A, cut from the whole QP's.
    p: DMatrix<f64>,
    am: DMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
}

impl QpBlock {
    #[allow(clippy::too_many_arguments)]
    fn new(
        p: &DMatrix<f64>,
        am: &DMatrix<f64>,
        vars: Vec<usize>,
        rows: Vec<usize>,
        moves: usize,
        m_in: usize,
        np3: usize,
        angle_rows: bool,
    ) -> Result<Self, ControlError> {
        let p = DMatrix::from_fn(vars.len(), vars.len(), |i, k| p[(vars[i], vars[k])]);
        let am = DMatrix::from_fn(rows.len(), vars.len(), |i, k| am[(rows[i], vars[k])]);
        let q = vec![0.0; vars.len()];
        let b = vec![1.0; rows.len()];
        let outputs = rows
            .iter()
            .filter(|&&r| r >= m_in && r < m_in + np3)
            .map(|&r| r - m_in)
            .collect();
        let qp = SoftAngleQp::new(
            &p,
            SparsePattern::upper_nonzeros_of(&p),
            &q,
            &am,
            SparsePattern::nonzeros_of(&am),
            &b,
            moves,
            rows.iter().filter(|&&r| r < m_in).count(),
            angle_rows,
        )?;
        Ok(Self {
            vars,
            rows,
            outputs,
            qp,
            p,
            am,
            q,
            b,
        })
    }

    /// Cuts its P and/or A from the whole QP's new values and hands them on.
    fn update(&mut self, whole: &(DMatrix<f64>, DMatrix<f64>), p: bool, a: bool) {
        let vars = &self.vars;
        if p {
            for (i, &vi) in vars.iter().enumerate() {
                for (k, &vk) in vars.iter().enumerate() {
                    self.p[(i, k)] = whole.0[(vi, vk)];
                }
            }
        }
        if a {
            for (i, &r) in self.rows.iter().enumerate() {
                for (k, &v) in vars.iter().enumerate() {
                    self.am[(i, k)] = whole.1[(r, v)];
                }
            }
        }
        self.qp
            .set_data(p.then_some(&self.p), a.then_some(&self.am));
    }
}

impl Disturbance {
    /// `a`, `e`: the continuous model's A and the disturbance's input
    /// matrix; `aa`, `ca`, `c`: the augmented model's A and output matrix
    /// and the angles' rows of x; `qphi`: Q̄Φ of the cost.
    fn new(
        a: &Matrix6<f64>,
        e: &Matrix6x3<f64>,
        ts: f64,
        (aa, ca, c): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
        qphi: &DMatrix<f64>,
    ) -> Self {
        let (_, bdd) = discretise_zoh(
            &DMatrix::from_column_slice(6, 6, a.as_slice()),
            &DMatrix::from_column_slice(6, 3, e.as_slice()),
            ts,
        );
        let mut bad = DMatrix::zeros(NA, 3);
        bad.view_mut((0, 0), (6, 3)).copy_from(&bdd);
        bad.view_mut((6, 0), (3, 3)).copy_from(&(c * &bdd));
        // A change Δd at sample k acts as a move would: rows C_a A_a^i B_ad.
        let np = qphi.nrows() / 3;
        let mut phi_d = DMatrix::zeros(3 * np, 3);
        let mut ca_pow = ca.clone();
        for i in 0..np {
            phi_d
                .view_mut((3 * i, 0), (3, 3))
                .copy_from(&(&ca_pow * &bad));
            ca_pow = &ca_pow * aa;
        }
        let kd = qphi.transpose() * &phi_d * 2.0;
        Self {
            bdd: Matrix6x3::from_column_slice(bdd.as_slice()),
            phi_d,
            kd,
        }
    }
}

/// The variables and constraint rows of each axis if the QP separates by
/// axis (move `3j + a` and slack `a` belong to axis `a`): no entry of P and
/// no constraint row joins two axes. `None` if one does.
fn axis_blocks(
    p: &DMatrix<f64>,
    am: &DMatrix<f64>,
    moves: usize,
) -> Option<[(Vec<usize>, Vec<usize>); 3]> {
    let axis = |v: usize| if v < moves { v % 3 } else { v - moves };
    let n = p.ncols();
    let p_separates = (0..n).all(|i| (0..n).all(|k| p[(i, k)] == 0.0 || axis(i) == axis(k)));
    if !p_separates {
        return None;
    }
    let mut blocks: [(Vec<usize>, Vec<usize>); 3] = Default::default();
    for (a, (vars, _)) in blocks.iter_mut().enumerate() {
        *vars = (0..n).filter(|&v| axis(v) == a).collect();
    }
    for r in 0..am.nrows() {
        let mut axes = (0..n).filter(|&v| am[(r, v)] != 0.0).map(axis);
        let a = axes.next()?;
        if axes.any(|other| other != a) {
            return None;
        }
        blocks[a].1.push(r);
    }
    Some(blocks)
}

impl VelocityFormMpc {
    /// `a`, `b`: the continuous model; `e`: the input matrix of a
    /// disturbance d held over the horizon (ẋ = A x + B u + E d), if the
    /// prediction has one; `r`: weights on the moves of its input;
    /// `input_rows`: the input constraints of the QP.
    pub fn new(
        (a, b, e): (&Matrix6<f64>, &Matrix6x3<f64>, Option<&Matrix6x3<f64>>),
        s: &MpcSettings,
        r: [f64; 3],
        input_rows: InputRows,
    ) -> Result<Self, ControlError> {
        Self::build((a, b, e), s, r, input_rows, true)
    }

    /// [`Self::new`]; `split_by_axis == false` keeps the whole QP even
    /// when it separates (the reference the split is tested against).
    fn build(
        (a, b, e): (&Matrix6<f64>, &Matrix6x3<f64>, Option<&Matrix6x3<f64>>),
        s: &MpcSettings,
        r: [f64; 3],
        input_rows: InputRows,
        split_by_axis: bool,
    ) -> Result<Self, ControlError> {
        check_settings(s)?;
        let (np, nc) = (s.np as usize, s.nc as usize);
        let (ad, bd) = discretise_zoh(
            &DMatrix::from_column_slice(6, 6, a.as_slice()),
            &DMatrix::from_column_slice(6, 3, b.as_slice()),
            s.ts_s,
        );
        let ad = Matrix6::from_column_slice(ad.as_slice());
        let bd = Matrix6x3::from_column_slice(bd.as_slice());
        let ad_inv = ad
            .try_inverse()
            .ok_or_else(|| ControlError::Settings("the discretised model is singular".into()))?;

        // Eq. 4.8: A_a = [Ad 0; C·Ad I], B_a = [Bd; C·Bd], y = [0 I] x_a.
        let mut c = DMatrix::zeros(3, 6);
        for (i, &row) in ANGLE_ROWS.iter().enumerate() {
            c[(i, row)] = 1.0;
        }
        let ad_d = DMatrix::from_column_slice(6, 6, ad.as_slice());
        let bd_d = DMatrix::from_column_slice(6, 3, bd.as_slice());
        let mut aa = DMatrix::zeros(NA, NA);
        aa.view_mut((0, 0), (6, 6)).copy_from(&ad_d);
        aa.view_mut((6, 0), (3, 6)).copy_from(&(&c * &ad_d));
        aa.view_mut((6, 6), (3, 3)).fill_with_identity();
        let mut ba = DMatrix::zeros(NA, 3);
        ba.view_mut((0, 0), (6, 3)).copy_from(&bd_d);
        ba.view_mut((6, 0), (3, 3)).copy_from(&(&c * &bd_d));
        let mut ca = DMatrix::zeros(3, NA);
        ca.view_mut((0, 6), (3, 3)).fill_with_identity();

        // F: rows C_a A_a^i; Φ: blocks C_a A_a^(i−1−j) B_a (i = 1..Np).
        let mut f = DMatrix::zeros(3 * np, NA);
        let mut markov = Vec::with_capacity(np);
        let mut ca_pow = ca.clone(); // C_a A_a^k
        for i in 0..np {
            markov.push(&ca_pow * &ba);
            ca_pow = &ca_pow * &aa;
            f.view_mut((3 * i, 0), (3, NA)).copy_from(&ca_pow);
        }
        let mut phi = DMatrix::zeros(3 * np, 3 * nc);
        for i in 0..np {
            for j in 0..nc.min(i + 1) {
                phi.view_mut((3 * i, 3 * j), (3, 3))
                    .copy_from(&markov[i - j]);
            }
        }
        let qbar = DVector::from_fn(3 * np, |k, _| s.q[k % 3]);
        let rbar = DVector::from_fn(3 * nc, |k, _| r[k % 3]);
        let qphi = DMatrix::from_fn(3 * np, 3 * nc, |i, j| qbar[i] * phi[(i, j)]);
        let h_tracking = phi.transpose() * &qphi;
        let mut h = h_tracking.clone();
        for k in 0..3 * nc {
            h[(k, k)] += rbar[k];
        }
        let kx = qphi.transpose() * &f * 2.0;
        let stack = DMatrix::from_fn(3 * np, 3, |i, j| f64::from(u8::from(i % 3 == j)));
        let kr = qphi.transpose() * stack * -2.0;
        let disturbance = e.map(|e| Disturbance::new(a, e, s.ts_s, (&aa, &ca, &c), &qphi));

        let angle_rows = s.angle_limits;
        let ns = if angle_rows { 3 } else { 0 };
        let n = 3 * nc + ns;
        let mut p = DMatrix::zeros(n, n);
        p.view_mut((0, 0), (3 * nc, 3 * nc)).copy_from(&(h * 2.0));
        for a in 0..ns {
            p[(3 * nc + a, 3 * nc + a)] = 2.0 * s.slack_weight;
        }

        let m_in = input_rows.count(nc);
        let m_ang = if angle_rows { 6 * np } else { 0 };
        let mut am = DMatrix::zeros(m_in + m_ang, n);
        input_rows.fill(&mut am, nc);
        if angle_rows {
            let o = m_in;
            am.view_mut((o, 0), (3 * np, 3 * nc)).copy_from(&phi);
            am.view_mut((o + 3 * np, 0), (3 * np, 3 * nc))
                .copy_from(&(-&phi));
            for i in 0..3 * np {
                am[(o + i, 3 * nc + i % 3)] = -1.0;
                am[(o + 3 * np + i, 3 * nc + i % 3)] = -1.0;
            }
        }
        let split = split_by_axis
            .then(|| axis_blocks(&p, &am, 3 * nc))
            .flatten();
        let layout = split.map_or_else(
            || vec![((0..n).collect(), (0..am.nrows()).collect())],
            Vec::from,
        );
        let blocks = layout
            .into_iter()
            .map(|(vars, rows)| {
                let moves = vars.iter().filter(|&&v| v < 3 * nc).count();
                QpBlock::new(&p, &am, vars, rows, moves, m_in, 3 * np, angle_rows)
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            nc,
            ad_inv,
            bd,
            f_angles: f,
            phi,
            kx,
            kr,
            input_rows,
            disturbance,
            angle_rows,
            blocks,
            plan: InputPlan::new(nc),
            last: None,
            xa: DVector::zeros(NA),
            fx: DVector::zeros(3 * np),
            q_moves: DVector::zeros(3 * nc),
            r_buf: DVector::zeros(3),
            q: vec![0.0; n],
            b: vec![1.0; am.nrows()],
            moves: vec![0.0; 3 * nc],
            h_tracking,
            whole: (p, am),
        })
    }

    /// The solves of its QPs so far, by the method that answered.
    pub fn qp_solves(&self) -> QpSolves {
        self.blocks
            .iter()
            .map(|blk| blk.qp.solves())
            .fold(QpSolves::default(), |a, b| a + b)
    }

    /// The augmented state, the free response of the angles and q.
    ///
    /// With a disturbance d held from sample k on, x(k+1) = Ad x + Bd u +
    /// Bdd d becomes Δx(k+1) = Ad Δx(k) + Bd Δu(k) + Bdd Δd(k) in the
    /// velocity form: a constant d cancels (the velocity form rejects it
    /// by itself), what the estimate adds is its change since the last
    /// sample, met one sample before Δx shows it, and d in x(k−1) when it
    /// has to be taken from the model.
    fn predict(
        &mut self,
        tick: u64,
        x: &Vector6<f64>,
        (u_prev, d): (&Vector3<f64>, &Vector3<f64>),
        r: &Vector3<f64>,
    ) {
        let (x_prev, d_prev) = match self.last {
            Some((t, xp, dp)) if tick == t.wrapping_add(1) => (xp, dp),
            _ => match &self.disturbance {
                Some(dist) => (self.ad_inv * (x - self.bd * u_prev - dist.bdd * d), *d),
                None => (self.ad_inv * (x - self.bd * u_prev), *d),
            },
        };
        // A non-finite estimate must not poison the next step's Δx.
        let finite = x.iter().all(|v| v.is_finite())
            && (self.disturbance.is_none() || d.iter().all(|v| v.is_finite()));
        self.last = finite.then_some((tick, *x, *d));
        let dx = x - x_prev;
        self.xa.rows_mut(0, 6).copy_from(&dx);
        for (i, &row) in ANGLE_ROWS.iter().enumerate() {
            self.xa[6 + i] = x[row];
        }
        self.r_buf.copy_from(r);
        // Yaw is a heading (the model does not depend on it): predict it
        // from the current heading as 0 and aim the short way round, so a
        // turn through ±π is like any other and the yaw limit bounds the turn
        // over the horizon, not the heading.
        self.xa[6 + 2] = 0.0;
        self.r_buf[2] = wrap_angle(r[2] - x[ANGLE_ROWS[2]]);
        self.fx.gemv(1.0, &self.f_angles, &self.xa, 0.0);
        self.q_moves.gemv(1.0, &self.kx, &self.xa, 0.0);
        self.q_moves.gemv(1.0, &self.kr, &self.r_buf, 1.0);
        if let Some(dist) = &self.disturbance {
            let change = d - d_prev;
            self.fx.gemv(1.0, &dist.phi_d, &change, 1.0);
            self.q_moves.gemv(1.0, &dist.kd, &change, 1.0);
        }
        let nc3 = 3 * self.nc;
        self.q[..nc3].copy_from_slice(self.q_moves.as_slice());
    }

    /// b of the input rows (from `u(k−1)`) and of the angle rows (from the
    /// free response).
    fn write_bounds(&mut self, u_prev: &Vector3<f64>, bounds: &InputBounds) {
        let row = self
            .input_rows
            .write_b(&mut self.b, self.nc, u_prev, bounds);
        if self.angle_rows {
            let n = self.fx.len();
            for (i, &fx) in self.fx.iter().enumerate() {
                let lim = ANGLE_LIMITS_RAD[i % 3];
                self.b[row + i] = lim - fx;
                self.b[row + n + i] = lim + fx;
            }
        }
    }

    /// New weights `r` on the moves and/or a new `G` of the coupled input
    /// rows, in place: the same P and A as [`Self::new`] would build with
    /// them (the same operations on the same numbers), on the patterns of
    /// set-up, and the memory of the last step (x(k−1), the plan) kept.
    /// Ignores a `G` if the QP was built without coupled rows.
    pub fn set_weights_and_rows(&mut self, r: Option<[f64; 3]>, coupled: Option<Matrix4x3<f64>>) {
        let nc3 = 3 * self.nc;
        if let Some(r) = r {
            for k in 0..nc3 {
                self.whole.0[(k, k)] = (self.h_tracking[(k, k)] + r[k % 3]) * 2.0;
            }
        }
        let coupled = coupled.filter(|_| self.input_rows.coupled.is_some());
        if coupled.is_some() {
            self.input_rows.coupled = coupled;
            self.input_rows.fill(&mut self.whole.1, self.nc);
        }
        for blk in &mut self.blocks {
            blk.update(&self.whole, r.is_some(), coupled.is_some());
        }
    }

    /// How many QPs a step solves: 3 when split by axis, else 1.
    #[cfg(test)]
    pub fn qp_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// One sample: the new input `u(k)` from the state `x(k)`, the input
    /// really applied over the last interval `u(k−1)`, the angle reference
    /// and the disturbance estimate `d` (read only if the model has one).
    /// `bounds` is used only if the QP was built with input rows. The
    /// iterations returned are those of all its QPs together.
    pub fn step(
        &mut self,
        tick: u64,
        x: &Vector6<f64>,
        (u_prev, d): (&Vector3<f64>, &Vector3<f64>),
        r: &Vector3<f64>,
        bounds: &InputBounds,
    ) -> (Vector3<f64>, SolveStatus, u32) {
        self.predict(tick, x, (u_prev, d), r);
        self.write_bounds(u_prev, bounds);
        let (mut iterations, mut solved) = (0, true);
        for blk in &mut self.blocks {
            for (q, &v) in blk.q.iter_mut().zip(&blk.vars) {
                *q = self.q[v];
            }
            for (b, &r) in blk.b.iter_mut().zip(&blk.rows) {
                *b = self.b[r];
            }
            let (phi, fx, vars, outputs) = (&self.phi, &self.fx, &blk.vars, &blk.outputs);
            // The angles this block's moves drive (Φ joins no two blocks).
            let angles_ok = |moves: &[f64]| {
                outputs.iter().all(|&i| {
                    let forced: f64 = moves.iter().zip(vars).map(|(m, &v)| phi[(i, v)] * m).sum();
                    (fx[i] + forced).abs() <= ANGLE_LIMITS_RAD[i % 3]
                })
            };
            let Some(it) = blk.qp.solve(None, || None, &blk.q, &blk.b, angles_ok) else {
                solved = false;
                break;
            };
            iterations += it;
            for (&m, &v) in blk.qp.moves().iter().zip(&blk.vars) {
                self.moves[v] = m;
            }
        }
        if solved {
            let moves = &self.moves;
            self.plan.store(u_prev, moves);
            let u = u_prev + Vector3::new(moves[0], moves[1], moves[2]);
            (u, SolveStatus::Solved, iterations)
        } else {
            self.plan.shift();
            let u = self.plan.first().unwrap_or(*u_prev);
            (u, SolveStatus::FellBack, 0)
        }
    }
}

/// Whether stacked predicted angles `[φ, θ, ψ, φ, …]` keep the limits.
pub(crate) fn within_angle_limits(y: &[f64]) -> bool {
    y.iter()
        .enumerate()
        .all(|(i, v)| v.abs() <= ANGLE_LIMITS_RAD[i % 3])
}

/// LMPC on the attitude model linearised at hover (docs/thesis.md, 'LMPC';
/// docs/controllers.md for `rotor_limits` and `offset_free`).
pub struct Lmpc {
    mpc: VelocityFormMpc,
    limits: Limits,
    rotor_limits: RotorLimits,
    offset_free: bool,
}

impl Lmpc {
    pub fn new(settings: &MpcSettings, vehicle: &VehicleParams) -> Result<Self, ControlError> {
        let (a, b) = hover_linearisation(&AttitudeCoefficients::new(vehicle));
        let limits = Limits::new(vehicle);
        let rows = InputRows {
            boxes: true,
            coupled: (settings.rotor_limits == RotorLimits::Coupled)
                .then_some(limits.rotors.torque),
        };
        let e = settings.offset_free.then(disturbance_input);
        Ok(Self {
            mpc: VelocityFormMpc::new((&a, &b, e.as_ref()), settings, settings.r, rows)?,
            limits,
            rotor_limits: settings.rotor_limits,
            offset_free: settings.offset_free,
        })
    }
}

impl AttitudeController for Lmpc {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Lmpc
    }

    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput {
        let mut bounds = InputBounds::boxes(-self.limits.torque, self.limits.torque);
        if self.rotor_limits == RotorLimits::Coupled {
            (bounds.coupled_lower, bounds.coupled_upper) =
                self.limits.rotors.bounds(self.limits.thrust(cmd));
        }
        let d = if self.offset_free {
            disturbance(est)
        } else {
            Vector3::zeros()
        };
        let (u, status, iterations) = self.mpc.step(
            est.stamp.tick,
            &attitude_state(est),
            (&applied_torques(est), &d),
            &reference(cmd),
            &bounds,
        );
        self.limits.output(cmd, &u, status, iterations)
    }

    fn qp_solves(&self) -> QpSolves {
        self.mpc.qp_solves()
    }
}

#[cfg(test)]
mod tests;
