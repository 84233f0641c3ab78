//! The dual active-set method of Goldfarb and Idnani (1983) for the QPs whose
//! unconstrained optimum breaks a limit: exact in a few steps where an
//! interior-point method takes 6–10 iterations, each a sparse LDL
//! factorisation, so it answers the per-axis QPs of the LMPC (six moves,
//! twelve input rows) several times faster than clarabel (the figures:
//! docs/performance.md, 'How the targets were met').
//!
//! It works in the coordinates w = Lᵀz of the Cholesky factor P = LLᵀ the
//! free optimum already has: the QP becomes min ½‖w + c‖² with c = L⁻¹q,
//! subject to vᵢᵀw ≤ bᵢ with vᵢ = L⁻¹aᵢ. Starting from the unconstrained
//! optimum w = −c it adds one violated row at a time, moving along the part
//! of its vᵢ orthogonal to the active rows and dropping an active row whose
//! multiplier reaches zero on the way, so every iterate is optimal for the
//! rows it has active. The active rows are kept as an orthonormal basis
//! (modified Gram–Schmidt, orthogonalised twice) and its triangular factor.
//!
//! The answer is accepted only as a KKT point: at the end w and the
//! multipliers are recomputed from the active set alone and checked
//! (multipliers ≥ 0, every row kept); P is positive definite, so a KKT point
//! is the one optimum. Anything else — an iteration cap reached, rows found
//! infeasible, a check failed — returns `None` and the caller asks clarabel.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

/// Row violations and negative multipliers below `TOL·(1 + scale)` count as
/// zero: clarabel's own tolerances are 1e-8.
const TOL: f64 = 1e-9;

/// A row is taken as dependent on the active ones when the part of it they
/// do not span is below this fraction of its norm.
const DEPENDENT: f64 = 1e-10;

pub(super) struct ActiveSet {
    n: usize,
    /// Aᵀ: column i is row aᵢ of A.
    at: DMatrix<f64>,
    /// Column i is vᵢ = L⁻¹aᵢ where `whitened[i]`.
    v: DMatrix<f64>,
    whitened: Vec<bool>,
    /// Active rows, their multipliers, and the factors `[v_active] = basis·r`.
    active: Vec<usize>,
    lambda: Vec<f64>,
    basis: DMatrix<f64>,
    r: DMatrix<f64>,
    c: DVector<f64>,
    w: DVector<f64>,
    /// The answer z = L⁻ᵀw, and A z.
    z: DVector<f64>,
    az: Vec<f64>,
    // Scratch of length n.
    s: DVector<f64>,
    d: DVector<f64>,
    step: DVector<f64>,
}

impl ActiveSet {
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            n,
            at: DMatrix::zeros(n, m),
            v: DMatrix::zeros(n, m),
            whitened: vec![false; m],
            active: Vec::with_capacity(n),
            lambda: Vec::with_capacity(n),
            basis: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            c: DVector::zeros(n),
            w: DVector::zeros(n),
            z: DVector::zeros(n),
            az: vec![0.0; m],
            s: DVector::zeros(n),
            d: DVector::zeros(n),
            step: DVector::zeros(n),
        }
    }

    /// New values of A, as CSC columns on the QP's pattern.
    pub fn set_a(&mut self, colptr: &[usize], rowval: &[usize], values: &[f64]) {
        self.at.fill(0.0);
        for c in 0..self.n {
            for k in colptr[c]..colptr[c + 1] {
                self.at[(c, rowval[k])] = values[k];
            }
        }
        self.forget_factor();
    }

    /// P changed: every vᵢ must be whitened again.
    pub fn forget_factor(&mut self) {
        self.whitened.fill(false);
    }

    pub fn z(&self) -> &[f64] {
        self.z.as_slice()
    }

    /// Solves min ½zᵀPz + qᵀz s.t. Az ≤ b, P = LLᵀ given by `chol`. Returns
    /// the changes of active set made, or `None` (see the module docs).
    pub fn solve(&mut self, chol: &Cholesky<f64, Dyn>, q: &[f64], b: &[f64]) -> Option<u32> {
        let l = chol.l_dirty();
        let m = b.len();
        self.active.clear();
        self.lambda.clear();
        self.c.copy_from_slice(q);
        l.solve_lower_triangular_unchecked_mut(&mut self.c);
        self.w.copy_from(&self.c);
        self.w.neg_mut();
        // Generous: on these QPs it ends after about as many changes as
        // rows end active; a cycle (possible only in degenerate cases) ends
        // here and goes to clarabel.
        let cap = 4 * (self.n + m) as u32;
        let mut changes = 0;
        loop {
            self.primal(l);
            let Some(p) = self.most_violated(b) else {
                break;
            };
            self.whiten(l, p);
            let mut lambda_p = 0.0;
            loop {
                changes += 1;
                if changes > cap {
                    return None;
                }
                let (d2, vp2) = self.direction(p);
                let violation = self.v.column(p).dot(&self.w) - b[p];
                let full = if d2 > DEPENDENT * DEPENDENT * vp2 {
                    violation / d2
                } else {
                    f64::INFINITY
                };
                // The active row whose multiplier reaches zero first.
                let mut partial = (f64::INFINITY, usize::MAX);
                for (j, &lam) in self.lambda.iter().enumerate() {
                    let rj = self.step[j];
                    if rj > 0.0 && lam / rj < partial.0 {
                        partial = (lam / rj, j);
                    }
                }
                let t = full.min(partial.0);
                if !t.is_finite() {
                    return None; // the rows cannot all be kept
                }
                if full.is_finite() {
                    self.w.axpy(t, &self.d, 1.0);
                }
                for (lam, rj) in self.lambda.iter_mut().zip(self.step.iter()) {
                    *lam -= t * rj;
                }
                lambda_p += t;
                if full <= partial.0 {
                    self.add(p, lambda_p, d2);
                    break;
                }
                self.drop(partial.1);
            }
        }
        self.polish(b);
        self.primal(l);
        self.is_kkt_point(l, q, b).then_some(changes)
    }

    /// The check of the answer, in the QP's own terms: P z + q + Aᵀλ = 0,
    /// λ ≥ 0, A z ≤ b, and the active rows held with equality.
    fn is_kkt_point(&mut self, l: &DMatrix<f64>, q: &[f64], b: &[f64]) -> bool {
        let near = |x: f64, scale: f64| x.abs() <= TOL * (1.0 + scale);
        let lambda_max = self.lambda.iter().fold(0.0_f64, |a, l| a.max(l.abs()));
        // d = P z + q + Aᵀλ, with P z = L w (the lower triangle of L).
        for i in 0..self.n {
            self.d[i] = q[i] + (0..=i).map(|j| l[(i, j)] * self.w[j]).sum::<f64>();
        }
        for (&row, &lam) in self.active.iter().zip(&self.lambda) {
            self.d.axpy(lam, &self.at.column(row), 1.0);
        }
        let q_max = q.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        self.z.iter().all(|v| v.is_finite())
            && self.d.iter().all(|&g| near(g, q_max + lambda_max))
            && self.lambda.iter().all(|&l| l >= -TOL * (1.0 + lambda_max))
            && self
                .az
                .iter()
                .zip(b)
                .all(|(az, b)| az - b <= TOL * (1.0 + b.abs()))
            && self
                .active
                .iter()
                .all(|&i| near(self.az[i] - b[i], b[i].abs()))
    }

    /// z = L⁻ᵀw and A z.
    fn primal(&mut self, l: &DMatrix<f64>) {
        self.z.copy_from(&self.w);
        l.tr_solve_lower_triangular_unchecked_mut(&mut self.z);
        let z = &self.z;
        for (i, az) in self.az.iter_mut().enumerate() {
            *az = self.at.column(i).dot(z);
        }
    }

    fn most_violated(&self, b: &[f64]) -> Option<usize> {
        let mut worst = None;
        let mut worst_excess = 0.0;
        for (i, (az, bi)) in self.az.iter().zip(b).enumerate() {
            let excess = az - bi - TOL * (1.0 + bi.abs());
            if excess > worst_excess && !self.active.contains(&i) {
                (worst, worst_excess) = (Some(i), excess);
            }
        }
        worst
    }

    fn whiten(&mut self, l: &DMatrix<f64>, i: usize) {
        if !self.whitened[i] {
            let mut vi = self.v.column_mut(i);
            vi.copy_from(&self.at.column(i));
            l.solve_lower_triangular_unchecked_mut(&mut vi);
            self.whitened[i] = true;
        }
    }

    /// For adding row p: the primal direction d (the part of −v_p the
    /// active rows do not span), the multipliers' rate `step` = r⁻¹·basisᵀv_p
    /// and `s` = basisᵀv_p. Returns (‖d‖², ‖v_p‖²).
    fn direction(&mut self, p: usize) -> (f64, f64) {
        let k = self.active.len();
        let vp = self.v.column(p);
        self.d.copy_from(&vp);
        self.s.fill(0.0);
        orthogonalise(&self.basis, k, &mut self.d, |j, x| self.s[j] += x);
        let d2 = self.d.norm_squared();
        self.d.neg_mut();
        for j in (0..k).rev() {
            let mut x = self.s[j];
            for i in j + 1..k {
                x -= self.r[(j, i)] * self.step[i];
            }
            self.step[j] = x / self.r[(j, j)];
        }
        (d2, vp.norm_squared())
    }

    /// Appends p, whose orthogonal part −d and coefficients s
    /// [`Self::direction`] just computed.
    fn add(&mut self, p: usize, lambda_p: f64, d2: f64) {
        let k = self.active.len();
        let norm = d2.sqrt();
        let mut col = self.basis.column_mut(k);
        col.copy_from(&self.d);
        col /= -norm;
        for j in 0..k {
            self.r[(j, k)] = self.s[j];
        }
        self.r[(k, k)] = norm;
        self.active.push(p);
        self.lambda.push(lambda_p);
    }

    /// Removes the j-th active row and refactors the rest.
    fn drop(&mut self, j: usize) {
        self.active.remove(j);
        self.lambda.remove(j);
        for k in 0..self.active.len() {
            self.d.copy_from(&self.v.column(self.active[k]));
            for i in 0..k {
                self.r[(i, k)] = 0.0;
            }
            orthogonalise(&self.basis, k, &mut self.d, |i, x| self.r[(i, k)] += x);
            let norm = self.d.norm();
            self.r[(k, k)] = norm;
            let mut col = self.basis.column_mut(k);
            col.copy_from(&self.d);
            col /= norm;
        }
    }

    /// The exact optimum of the active rows held as equalities: with
    /// N = basis·r, λ = −r⁻¹g and w = −c + basis·g, g = basisᵀc + r⁻ᵀb_W.
    fn polish(&mut self, b: &[f64]) {
        let k = self.active.len();
        // s ← g (forward substitution on rᵀ).
        for j in 0..k {
            let mut x = b[self.active[j]];
            for i in 0..j {
                x -= self.r[(i, j)] * self.s[i];
            }
            self.s[j] = x / self.r[(j, j)];
        }
        for j in 0..k {
            self.s[j] += self.basis.column(j).dot(&self.c);
        }
        self.w.copy_from(&self.c);
        self.w.neg_mut();
        for j in 0..k {
            self.w.axpy(self.s[j], &self.basis.column(j), 1.0);
        }
        for j in (0..k).rev() {
            let mut x = self.s[j];
            for i in j + 1..k {
                x -= self.r[(j, i)] * self.lambda[i];
            }
            self.lambda[j] = x / self.r[(j, j)];
        }
        for l in &mut self.lambda {
            *l = -*l;
        }
    }
}

/// Removes from `d` its components along the first `k` (orthonormal) columns
/// of `basis`, passing each coefficient to `coefficient(j, ·)`. Twice: one
/// pass of Gram–Schmidt loses orthogonality on nearly dependent rows.
fn orthogonalise(
    basis: &DMatrix<f64>,
    k: usize,
    d: &mut DVector<f64>,
    mut coefficient: impl FnMut(usize, f64),
) {
    for _ in 0..2 {
        for j in 0..k {
            let bj = basis.column(j);
            let x = bj.dot(d);
            d.axpy(-x, &bj, 1.0);
            coefficient(j, x);
        }
    }
}
