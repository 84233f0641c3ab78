//! Dryden turbulence, MIL-F-8785C low altitude (docs/robustness.md, 'Dryden
//! turbulence'), stepped on the plant's fixed step.
//!
//! Each forming filter is written in state space (ẋ = Ax + Bn, y = Cx; all
//! three are strictly proper) and discretised exactly for white input of
//! intensity π (one-sided PSD 1 per rad/s) by Van Loan's method: over a
//! step h, x_{k+1} = Φ x_k + q_k with Φ = e^{Ah} and q_k ~ N(0, Q_d),
//! Q_d = ∫₀ʰ e^{Aτ} B π Bᵀ e^{Aᵀτ} dτ. The samples y_k = C x_k then have the
//! statistics of the continuous process at the step times, for any h (no
//! N(0, π/h) held input, no discretisation error). Each filter starts from
//! its stationary distribution, so the series is stationary from t = 0.
//!
//! The series depends only on the seed and the settings: it never reads the
//! flown state. The generator is Xoshiro256++ (a fixed algorithm, so a seed
//! gives the same air on every build and machine) keyed by the seed and the
//! purpose, and each filter draws two standard normals a step, u, v, w in
//! that order.

use nalgebra::{DMatrix, Matrix2, RowVector2, Vector2, Vector3};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, StandardNormal};
use shared_types::scenario::{FOOT_M, Turbulence};
use std::f64::consts::PI;

/// σ (m/s) and scale length L (m) of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisScale {
    pub sigma_m_s: f64,
    pub length_m: f64,
}

/// The model's constants for one flight: `[u, v, w]` scales and the
/// airspeed V of the frozen-field assumption.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrydenScales {
    pub axes: [AxisScale; 3],
    pub airspeed_m_s: f64,
}

impl DrydenScales {
    /// MIL-F-8785C low altitude for W20 (m/s) at `altitude_m` (floored at
    /// 10 ft), V = max(|mean wind|, 1 m/s).
    pub fn new(w20_m_s: f64, altitude_m: f64, mean_wind_m_s: [f64; 3]) -> Self {
        let h_ft = (altitude_m / FOOT_M).max(10.0);
        let k = 0.177 + 0.000823 * h_ft;
        let sigma_w = 0.1 * w20_m_s;
        let horizontal = AxisScale {
            sigma_m_s: sigma_w / k.powf(0.4),
            length_m: h_ft / k.powf(1.2) * FOOT_M,
        };
        let vertical = AxisScale {
            sigma_m_s: sigma_w,
            length_m: h_ft * FOOT_M,
        };
        Self {
            axes: [horizontal, horizontal, vertical],
            airspeed_m_s: Vector3::from(mean_wind_m_s).norm().max(1.0),
        }
    }
}

/// One forming filter, discretised; a first-order filter uses the first
/// state only.
#[derive(Debug, Clone)]
struct Filter {
    phi: Matrix2<f64>,
    /// Lower factor of Q_d: q_k = noise · z, z ~ N(0, I).
    noise: Matrix2<f64>,
    c: RowVector2<f64>,
    x: Vector2<f64>,
}

impl Filter {
    /// H_u(s) = σ √(2L/(πV)) / (1 + (L/V) s).
    fn first_order(s: AxisScale, v: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let t = s.length_m / v;
        let gain = s.sigma_m_s * (2.0 * s.length_m / (PI * v)).sqrt();
        (
            DMatrix::from_element(1, 1, -1.0 / t),
            DMatrix::from_element(1, 1, gain / t),
            DMatrix::from_element(1, 1, 1.0),
        )
    }

    /// H_v(s) = σ √(L/(πV)) (1 + √3 (L/V) s) / (1 + (L/V) s)², in
    /// companion form.
    fn second_order(s: AxisScale, v: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let t = s.length_m / v;
        let gain = s.sigma_m_s * (s.length_m / (PI * v)).sqrt();
        (
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0 / (t * t), -2.0 / t]),
            DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
            DMatrix::from_row_slice(1, 2, &[gain / (t * t), 3f64.sqrt() * gain / t]),
        )
    }

    /// Discretised over `h` and started from the stationary distribution.
    fn new(
        (a, b, c): (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>),
        h: f64,
        rng: &mut Xoshiro256PlusPlus,
    ) -> Self {
        let n = a.nrows();
        let q = &b * b.transpose() * PI;
        // Van Loan: exp([[−A, Q], [0, Aᵀ]] h) = [[·, E12], [0, Φᵀ]], Q_d = Φ E12.
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        m.view_mut((0, 0), (n, n)).copy_from(&(-&a));
        m.view_mut((0, n), (n, n)).copy_from(&q);
        m.view_mut((n, n), (n, n)).copy_from(&a.transpose());
        let e = (m * h).exp();
        let phi = e.view((n, n), (n, n)).transpose();
        let qd = &phi * e.view((0, n), (n, n));
        let p = stationary_covariance(&a, &q);
        let mut filter = Self {
            phi: padded(&phi),
            noise: padded(&lower_factor(&qd)),
            c: RowVector2::from_fn(|_, j| if j < n { c[(0, j)] } else { 0.0 }),
            x: Vector2::zeros(),
        };
        filter.x = padded(&lower_factor(&p)) * normals(rng);
        filter
    }

    fn output(&self) -> f64 {
        (self.c * self.x)[0]
    }

    fn step(&mut self, rng: &mut Xoshiro256PlusPlus) {
        self.x = self.phi * self.x + self.noise * normals(rng);
    }
}

/// Two standard normals, drawn in a fixed order.
fn normals(rng: &mut Xoshiro256PlusPlus) -> Vector2<f64> {
    Vector2::from_fn(|_, _| StandardNormal.sample(rng))
}

/// `m` (1×1 or 2×2) in the top-left corner of a 2×2 of zeros.
fn padded(m: &DMatrix<f64>) -> Matrix2<f64> {
    Matrix2::from_fn(|i, j| m.get((i, j)).copied().unwrap_or(0.0))
}

/// P of A P + P Aᵀ + Q = 0 (A stable), by (I⊗A + A⊗I) vec P = −vec Q.
fn stationary_covariance(a: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let eye = DMatrix::identity(n, n);
    let lhs = eye.kronecker(a) + a.kronecker(&eye);
    let rhs = -DMatrix::from_column_slice(n * n, 1, q.as_slice());
    let vec_p = lhs
        .lu()
        .solve(&rhs)
        .expect("a stable filter has one stationary covariance");
    let p = DMatrix::from_column_slice(n, n, vec_p.as_slice());
    (&p + p.transpose()) * 0.5
}

/// L with L Lᵀ = S for a covariance S (symmetrised first).
fn lower_factor(s: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = (s + s.transpose()) * 0.5;
    sym.cholesky()
        .expect("the forming filters are controllable: their noise covariance is positive definite")
        .l()
}

/// The turbulence of one flight, world frame, one sample per plant step.
#[derive(Debug, Clone)]
pub struct Dryden {
    scales: DrydenScales,
    /// `[u, v, w]` filters and their directions in the world frame.
    filters: [Filter; 3],
    axes: [Vector3<f64>; 3],
    rng: Xoshiro256PlusPlus,
}

impl Dryden {
    /// For `settings` with the flight's mean wind (sets V and the u axis)
    /// and the altitude to use when the settings give none, on steps of
    /// `step_s`.
    pub fn new(
        settings: &Turbulence,
        mean_wind_m_s: [f64; 3],
        default_altitude_m: f64,
        step_s: f64,
    ) -> Self {
        let altitude = settings.altitude_m.unwrap_or(default_altitude_m);
        let scales = DrydenScales::new(settings.resolved_w20_m_s(), altitude, mean_wind_m_s);
        let mut rng = Xoshiro256PlusPlus::from_seed(keyed_seed(settings.seed));
        let v = scales.airspeed_m_s;
        let [su, sv, sw] = scales.axes;
        let filters = [
            Filter::new(Filter::first_order(su, v), step_s, &mut rng),
            Filter::new(Filter::second_order(sv, v), step_s, &mut rng),
            Filter::new(Filter::second_order(sw, v), step_s, &mut rng),
        ];
        let horizontal = Vector3::new(mean_wind_m_s[0], mean_wind_m_s[1], 0.0);
        let u = horizontal.try_normalize(0.0).unwrap_or_else(Vector3::x);
        let axes = [u, Vector3::z().cross(&u), Vector3::z()];
        Self {
            scales,
            filters,
            axes,
            rng,
        }
    }

    pub fn scales(&self) -> &DrydenScales {
        &self.scales
    }

    /// `[u, v, w]` of the current step, m/s, along the model's axes.
    pub fn components(&self) -> [f64; 3] {
        self.filters.each_ref().map(Filter::output)
    }

    /// The current step's turbulence in the world frame, m/s.
    pub fn velocity_m_s(&self) -> [f64; 3] {
        let c = self.components();
        (self.axes[0] * c[0] + self.axes[1] * c[1] + self.axes[2] * c[2]).into()
    }

    /// On to the next step.
    pub fn step(&mut self) {
        for f in &mut self.filters {
            f.step(&mut self.rng);
        }
    }
}

/// The generator's key: the scenario's seed and what it is for, so the
/// turbulence never shares a stream with the sensors of the same seed.
fn keyed_seed(seed: u64) -> [u8; 32] {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..15].copy_from_slice(b"dryden/");
    key
}
