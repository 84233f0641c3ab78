//! What the three MPCs share: the settings check, the limits they respect,
//! the state they read from an estimate, and the input plan they keep so a
//! failed solve can fall back to the previous plan shifted by one sample.

use crate::qp::{Qp, QpSolves, SparsePattern};
use crate::{ControlError, ControlOutput};
use nalgebra::{DMatrix, Matrix4x3, Matrix6x3, Vector3, Vector4, Vector6};
use quadmpc_model::Mixer;
use shared_types::scenario::MpcSettings;
use shared_types::{AttitudeCommand, SolveStatus, StateEstimate, VehicleParams};
use std::f64::consts::{FRAC_PI_2, PI};

/// |φ|, |θ| < π/2 and |ψ| < π (thesis eq. 4.34–4.36). The MPCs predict yaw
/// from the current heading, so the last bounds the turn over a horizon.
pub(crate) const ANGLE_LIMITS_RAD: [f64; 3] = [FRAC_PI_2, FRAC_PI_2, PI];

/// Rows of the roll, pitch and yaw angles in the attitude state
/// `[φ, φ̇, θ, θ̇, ψ, ψ̇]`.
pub(crate) const ANGLE_ROWS: [usize; 3] = [0, 2, 4];

pub(crate) fn check_settings(s: &MpcSettings) -> Result<(), ControlError> {
    let bad = |m: String| Err(ControlError::Settings(m));
    if !(s.ts_s.is_finite() && s.ts_s > 0.0) {
        return bad(format!("ts_s must be > 0, got {}", s.ts_s));
    }
    if s.np == 0 || s.nc == 0 || s.nc > s.np {
        return bad(format!(
            "need 1 <= nc <= np, got np = {}, nc = {}",
            s.np, s.nc
        ));
    }
    if s.q.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return bad(format!("q must be >= 0, got {:?}", s.q));
    }
    if s.r.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return bad(format!("r must be > 0, got {:?}", s.r));
    }
    if !(s.slack_weight.is_finite() && s.slack_weight > 0.0) {
        return bad(format!("slack_weight must be > 0, got {}", s.slack_weight));
    }
    if s.max_iterations == 0 {
        return bad("max_iterations must be at least 1".into());
    }
    if !(s.tolerance.is_finite() && s.tolerance > 0.0) {
        return bad(format!("tolerance must be > 0, got {}", s.tolerance));
    }
    Ok(())
}

/// The actuator limits an attitude controller answers within.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limits {
    /// `[|U2|max, |U3|max, |U4|max]`, N·m.
    pub torque: Vector3<f64>,
    pub max_thrust: f64,
    pub rotors: RotorRows,
}

impl Limits {
    pub fn new(v: &VehicleParams) -> Self {
        Self {
            torque: Vector3::from(v.torque_limits_nm()),
            max_thrust: v.max_thrust_n(),
            rotors: RotorRows::new(v),
        }
    }

    /// The thrust the answer will carry (see [`Self::output`]).
    pub fn thrust(&self, cmd: &AttitudeCommand) -> f64 {
        cmd.thrust.clamp(0.0, self.max_thrust)
    }

    /// The final answer: torques clamped to their limits, the commanded
    /// thrust passed through within `[0, max]` (what the rotors then make of
    /// it is the plant's business). Non-finite torques never leave.
    pub fn output(
        &self,
        cmd: &AttitudeCommand,
        torque: &Vector3<f64>,
        status: SolveStatus,
        iterations: u32,
    ) -> ControlOutput {
        let (torque, status) = if torque.iter().all(|v| v.is_finite()) {
            (*torque, status)
        } else {
            (Vector3::zeros(), SolveStatus::FellBack)
        };
        let t = torque.zip_map(&self.torque, |u, l| u.clamp(-l, l));
        ControlOutput {
            u: [self.thrust(cmd), t[0], t[1], t[2]],
            status,
            iterations,
        }
    }
}

/// The rotor limits 0 ≤ ωᵢ² ≤ ωmax² on the torques at a given thrust,
/// through the mixer's linear map (eq. 3.34): lo(U1) ≤ G·[U2, U3, U4] ≤
/// hi(U1), each row in units of ωmax² so that it weighs like a box row.
///
/// At hover the set is larger than the torque boxes on each axis alone (a
/// box keeps the other rotors at hover speed, one rotor may instead stop)
/// and smaller on combinations (no rotor below 0 rpm), so the MPCs keep the
/// boxes and add these rows: the intersection is what they respect.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RotorRows {
    /// G: ωᵢ²/ωmax² per N·m of each torque.
    pub torque: Matrix4x3<f64>,
    /// ωᵢ²/ωmax² per N of thrust.
    thrust: Vector4<f64>,
}

impl RotorRows {
    pub fn new(v: &VehicleParams) -> Self {
        let mixer = Mixer::new(v);
        let m = mixer.squared_speed_map();
        let scale = 1.0 / mixer.max_squared_speed();
        Self {
            torque: Matrix4x3::from_fn(|i, j| m[i][j + 1] * scale),
            thrust: Vector4::from_fn(|i, _| m[i][0] * scale),
        }
    }

    /// `(lo, hi)` of G·U at thrust `thrust_n`: the thrust's share of each
    /// rotor leaves −t ≤ G·U ≤ 1 − t. Both contain U = 0 for a thrust
    /// within [0, max], so the rows are always feasible.
    pub fn bounds(&self, thrust_n: f64) -> (Vector4<f64>, Vector4<f64>) {
        let t = self.thrust * thrust_n;
        (-t, Vector4::repeat(1.0) - t)
    }
}

/// Bounds on the absolute input over the control horizon: per axis, and
/// on the coupled rows G·u (see [`InputRows`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct InputBounds {
    pub lower: Vector3<f64>,
    pub upper: Vector3<f64>,
    pub coupled_lower: Vector4<f64>,
    pub coupled_upper: Vector4<f64>,
}

impl InputBounds {
    /// Per-axis bounds only (the QP has no coupled rows).
    pub fn boxes(lower: Vector3<f64>, upper: Vector3<f64>) -> Self {
        Self {
            lower,
            upper,
            coupled_lower: Vector4::zeros(),
            coupled_upper: Vector4::zeros(),
        }
    }
}

/// The input constraints a [`VelocityFormMpc`] carries on every move of
/// the control horizon.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct InputRows {
    /// A box on each input.
    pub boxes: bool,
    /// `G` of rows lo ≤ G·u ≤ hi that join the axes (the rotors).
    pub coupled: Option<Matrix4x3<f64>>,
}

impl InputRows {
    /// How many rows they take over `nc` moves.
    pub fn count(&self, nc: usize) -> usize {
        let boxes = if self.boxes { 6 * nc } else { 0 };
        boxes + self.coupled.map_or(0, |_| 8 * nc)
    }

    /// Their entries in the leading rows of A: Σₗ≤ⱼ Δuₗ (the boxes), then
    /// G·Σₗ≤ⱼ Δuₗ (the coupled rows), each once with + (upper) and once
    /// with − (lower); [`Self::write_b`] writes their b.
    pub fn fill(&self, am: &mut DMatrix<f64>, nc: usize) {
        let mut o = 0;
        if self.boxes {
            for j in 0..nc {
                for l in 0..=j {
                    for ax in 0..3 {
                        am[(3 * j + ax, 3 * l + ax)] = 1.0;
                        am[(3 * nc + 3 * j + ax, 3 * l + ax)] = -1.0;
                    }
                }
            }
            o = 6 * nc;
        }
        let Some(g) = self.coupled else { return };
        for j in 0..nc {
            for l in 0..=j {
                for (k, ax) in (0..4).flat_map(|k| (0..3).map(move |ax| (k, ax))) {
                    am[(o + 4 * j + k, 3 * l + ax)] = g[(k, ax)];
                    am[(o + 4 * nc + 4 * j + k, 3 * l + ax)] = -g[(k, ax)];
                }
            }
        }
    }

    /// Their b from the input really applied, `u(k−1)`: bound − (what
    /// u(k−1) already takes). Returns the first row after them.
    pub fn write_b(
        &self,
        b: &mut [f64],
        nc: usize,
        u_prev: &Vector3<f64>,
        bounds: &InputBounds,
    ) -> usize {
        let nc3 = 3 * nc;
        let mut row = 0;
        if self.boxes {
            for j in 0..nc {
                for ax in 0..3 {
                    b[3 * j + ax] = bounds.upper[ax] - u_prev[ax];
                    b[nc3 + 3 * j + ax] = u_prev[ax] - bounds.lower[ax];
                }
            }
            row = 2 * nc3;
        }
        if let Some(g) = &self.coupled {
            let gu = g * u_prev;
            for j in 0..nc {
                for k in 0..4 {
                    b[row + 4 * j + k] = bounds.coupled_upper[k] - gu[k];
                    b[row + 4 * nc + 4 * j + k] = gu[k] - bounds.coupled_lower[k];
                }
            }
            row += 8 * nc;
        }
        row
    }
}

/// `[φ, φ̇, θ, θ̇, ψ, ψ̇]` from an estimate.
pub(crate) fn attitude_state(est: &StateEstimate) -> Vector6<f64> {
    let [r, p, y] = est.attitude;
    let [rr, pr, yr] = est.euler_rates;
    Vector6::new(r, rr, p, pr, y, yr)
}

/// The estimate's angular-acceleration disturbance `[φ̈, θ̈, ψ̈]`, rad/s².
pub(crate) fn disturbance(est: &StateEstimate) -> Vector3<f64> {
    Vector3::from(est.angular_accel_disturbance)
}

/// E of ẋ = f(x, u) + E·d: the disturbance adds to the Euler-angle
/// accelerations, the rate rows of the attitude state.
pub(crate) fn disturbance_input() -> Matrix6x3<f64> {
    let mut e = Matrix6x3::zeros();
    for (axis, &row) in ANGLE_ROWS.iter().enumerate() {
        e[(row + 1, axis)] = 1.0;
    }
    e
}

/// The torques `[U2, U3, U4]` the plant really applied last interval.
pub(crate) fn applied_torques(est: &StateEstimate) -> Vector3<f64> {
    Vector3::new(est.applied[1], est.applied[2], est.applied[3])
}

pub(crate) fn reference(cmd: &AttitudeCommand) -> Vector3<f64> {
    Vector3::new(cmd.roll, cmd.pitch, cmd.yaw)
}

/// An MPC's QP with its soft angle limits, solved lazily.
///
/// The full QP has the moves, one slack per angle, the input rows and the
/// angle rows (in that order); the relaxed QP is its leading block: the
/// moves and the input rows only. The relaxed QP is solved first. When the
/// angles its solution predicts keep the limits, that solution is optimal
/// for the full QP as well (the optimum of a relaxation that is feasible is
/// optimal), so the angle rows, which make a solve several times dearer,
/// are only paid for by a plan that would otherwise break a limit.
pub(crate) struct SoftAngleQp {
    relaxed: Qp,
    full: Option<Qp>,
    moves: usize,
    used_full: bool,
}

impl SoftAngleQp {
    /// `p`, `a`, `q`, `b` and the patterns describe the full QP; without
    /// angle rows (`angle_rows == false`) the full QP is never built.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        p: &DMatrix<f64>,
        p_pattern: SparsePattern,
        q: &[f64],
        a: &DMatrix<f64>,
        a_pattern: SparsePattern,
        b: &[f64],
        moves: usize,
        input_rows: usize,
        angle_rows: bool,
    ) -> Result<Self, ControlError> {
        let setup = |e: crate::qp::QpError| ControlError::Settings(e.to_string());
        let relaxed = Qp::new(
            p,
            p_pattern.leading_block(moves, moves),
            q,
            a,
            a_pattern.leading_block(input_rows, moves),
            b,
        )
        .map_err(setup)?;
        let full = if angle_rows {
            Some(Qp::new(p, p_pattern, q, a, a_pattern, b).map_err(setup)?)
        } else {
            None
        };
        Ok(Self {
            relaxed,
            full,
            moves,
            used_full: false,
        })
    }

    /// Solves with the current data (`p` given when it changed since the
    /// last call, `a` giving A when it changed and the full QP is needed:
    /// its angle rows are only worth making then); `angles_ok` tells whether
    /// the angles predicted by a relaxed solution's moves keep the limits.
    /// Returns the interior-point iterations of the solves made, or `None`
    /// if no usable solution.
    pub fn solve<'m>(
        &mut self,
        p: Option<&DMatrix<f64>>,
        a: impl FnOnce() -> Option<&'m DMatrix<f64>>,
        q: &[f64],
        b: &[f64],
        angles_ok: impl FnOnce(&[f64]) -> bool,
    ) -> Option<u32> {
        if let Some(p) = p {
            self.relaxed.set_p(p);
        }
        self.relaxed.set_q(q);
        self.relaxed.set_b(b);
        let first = self.relaxed.solve();
        self.used_full = false;
        if first.solved && (self.full.is_none() || angles_ok(&self.relaxed.z()[..self.moves])) {
            return Some(first.iterations);
        }
        let full = self.full.as_mut()?;
        if let Some(p) = p {
            full.set_p(p);
        }
        if let Some(a) = a() {
            full.set_a(a);
        }
        full.set_q(q);
        full.set_b(b);
        let second = full.solve();
        self.used_full = true;
        second
            .solved
            .then_some(first.iterations + second.iterations)
    }

    /// New values of P and/or A (the full QP's, on the patterns of set-up)
    /// for both QPs at once, so the full one is current when next needed.
    pub fn set_data(&mut self, p: Option<&DMatrix<f64>>, a: Option<&DMatrix<f64>>) {
        for qp in std::iter::once(&mut self.relaxed).chain(self.full.as_mut()) {
            if let Some(p) = p {
                qp.set_p(p);
            }
            if let Some(a) = a {
                qp.set_a(a);
            }
        }
    }

    /// The solves of both QPs so far, by the method that answered.
    pub fn solves(&self) -> QpSolves {
        let full = self.full.as_ref().map(Qp::solves).unwrap_or_default();
        self.relaxed.solves() + full
    }

    /// The moves of the last usable solution.
    pub fn moves(&self) -> &[f64] {
        let qp = match (&self.full, self.used_full) {
            (Some(full), true) => full,
            _ => &self.relaxed,
        };
        &qp.z()[..self.moves]
    }
}

/// Inputs planned over the control horizon (absolute values, the last one
/// held to the end of the prediction horizon).
#[derive(Debug, Clone)]
pub(crate) struct InputPlan {
    inputs: Vec<Vector3<f64>>,
    valid: bool,
}

impl InputPlan {
    pub fn new(nc: usize) -> Self {
        Self {
            inputs: vec![Vector3::zeros(); nc],
            valid: false,
        }
    }

    /// Stores the plan given as moves `[Δu₀; Δu₁; …]` from `u_prev`.
    pub fn store(&mut self, u_prev: &Vector3<f64>, moves: &[f64]) {
        let mut u = *u_prev;
        for (j, slot) in self.inputs.iter_mut().enumerate() {
            u += Vector3::new(moves[3 * j], moves[3 * j + 1], moves[3 * j + 2]);
            *slot = u;
        }
        self.valid = true;
    }

    /// Advances the plan by one sample, holding its last input.
    pub fn shift(&mut self) {
        self.inputs.rotate_left(1);
        let n = self.inputs.len();
        if n > 1 {
            self.inputs[n - 1] = self.inputs[n - 2];
        }
    }

    /// The plan's input for this sample, if there is a plan.
    pub fn first(&self) -> Option<Vector3<f64>> {
        self.valid.then(|| self.inputs[0])
    }

    /// The plan as moves from `u_prev` (all zero, i.e. hold `u_prev`, if
    /// there is no plan yet).
    pub fn moves_from(&self, u_prev: &Vector3<f64>, out: &mut [f64]) {
        if !self.valid {
            out.fill(0.0);
            return;
        }
        let mut last = *u_prev;
        for (j, u) in self.inputs.iter().enumerate() {
            let d = u - last;
            out[3 * j..3 * j + 3].copy_from_slice(d.as_slice());
            last = *u;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_shifts_holding_its_last_input_and_round_trips_as_moves() {
        let mut plan = InputPlan::new(3);
        assert_eq!(plan.first(), None);
        let u0 = Vector3::new(0.1, 0.0, 0.0);
        plan.store(&u0, &[0.1, 0.0, 0.0, 0.2, 0.0, 0.0, 0.3, 0.0, -0.1]);
        assert_eq!(plan.first(), Some(Vector3::new(0.2, 0.0, 0.0)));
        plan.shift();
        assert_eq!(plan.first(), Some(Vector3::new(0.4, 0.0, 0.0)));
        let mut moves = [0.0; 9];
        plan.moves_from(&Vector3::new(0.2, 0.0, 0.0), &mut moves);
        // Inputs now 0.4, 0.7, 0.7 (last held), yaw −0.1 from the second on.
        let expect = [0.2, 0.0, 0.0, 0.3, 0.0, -0.1, 0.0, 0.0, 0.0];
        for (m, e) in moves.iter().zip(expect) {
            assert!((m - e).abs() < 1e-12, "{moves:?}");
        }
    }

    #[test]
    fn output_clamps_torques_and_thrust_and_never_passes_nan() {
        let v = VehicleParams::default();
        let l = Limits::new(&v);
        let cmd = AttitudeCommand {
            thrust: 100.0,
            ..Default::default()
        };
        let out = l.output(&cmd, &Vector3::new(5.0, -5.0, 0.1), SolveStatus::Solved, 3);
        assert_eq!(out.u[0], v.max_thrust_n());
        assert_eq!(out.u[1], v.torque_limits_nm()[0]);
        assert_eq!(out.u[2], -v.torque_limits_nm()[1]);
        assert_eq!(out.u[3], 0.1);
        let out = l.output(
            &cmd,
            &Vector3::new(f64::NAN, 0.0, 0.0),
            SolveStatus::Solved,
            3,
        );
        assert_eq!(out.status, SolveStatus::FellBack);
        assert!(out.u.iter().all(|v| v.is_finite()));
    }
}
