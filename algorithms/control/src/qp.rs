//! A thin wrapper over clarabel for the QPs of the MPCs:
//!
//! ```text
//! min ½ zᵀP z + qᵀz   s.t.   A z ≤ b
//! ```
//!
//! The sparsity of P and A is fixed when the QP is built; afterwards only
//! values change. clarabel 0.11 updates data in place (`update_q`,
//! `update_b`, `update_P`, `update_A` overwrite its internal copies, reapply
//! the equilibration computed at set-up and keep the symbolic factorisation),
//! so a solve allocates nothing on our side and no solver is rebuilt. That
//! needs presolve off (it could drop rows) and structural zeros kept, which
//! is what [`Qp::new`] sets. clarabel is an interior-point method: every
//! solve starts from its own default point (0.11 has no warm start), so
//! "warm" here means warm data, not a warm-started iterate. Before clarabel
//! each solve tries the unconstrained optimum (one Cholesky solve with a
//! factor made at set-up): when no limit is active that is the answer, with
//! 0 iterations. When a limit is active, the dual active-set method of
//! `active_set` continues from that optimum on the same factor and, when
//! it ends at a verified KKT point, answers; clarabel solves what it does
//! not (an iteration cap, infeasible rows, a failed check).

mod active_set;

use active_set::ActiveSet;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

/// Which entries of a dense source matrix a sparse matrix stores, in CSC
/// order, with the source (column-major) index of each so values can be
/// refreshed from the dense copy. The sparse matrix may be a leading block
/// of its source.
#[derive(Debug, Clone)]
pub struct SparsePattern {
    nrows: usize,
    ncols: usize,
    source_shape: (usize, usize),
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    source_index: Vec<usize>,
}

impl SparsePattern {
    /// Stores entry `(r, c)` of an `nrows × ncols` matrix where `keep(r, c)`.
    pub fn from_mask(nrows: usize, ncols: usize, keep: impl Fn(usize, usize) -> bool) -> Self {
        let mut colptr = Vec::with_capacity(ncols + 1);
        let mut rowval = Vec::new();
        let mut source_index = Vec::new();
        colptr.push(0);
        for c in 0..ncols {
            for r in 0..nrows {
                if keep(r, c) {
                    rowval.push(r);
                    source_index.push(r + c * nrows);
                }
            }
            colptr.push(rowval.len());
        }
        Self {
            nrows,
            ncols,
            source_shape: (nrows, ncols),
            colptr,
            rowval,
            source_index,
        }
    }

    /// The entries of `m` that are not exactly zero: the structure of a
    /// matrix whose values never change.
    pub fn nonzeros_of(m: &DMatrix<f64>) -> Self {
        Self::from_mask(m.nrows(), m.ncols(), |r, c| m[(r, c)] != 0.0)
    }

    /// Upper triangle of the nonzeros of a symmetric `m` (clarabel's P).
    pub fn upper_nonzeros_of(m: &DMatrix<f64>) -> Self {
        Self::from_mask(m.nrows(), m.ncols(), |r, c| r <= c && m[(r, c)] != 0.0)
    }

    /// The same pattern cut to its leading `nrows × ncols` block, still
    /// reading from the full source matrix.
    pub fn leading_block(&self, nrows: usize, ncols: usize) -> Self {
        let mut colptr = Vec::with_capacity(ncols + 1);
        let mut rowval = Vec::new();
        let mut source_index = Vec::new();
        colptr.push(0);
        for c in 0..ncols.min(self.ncols) {
            for k in self.colptr[c]..self.colptr[c + 1] {
                if self.rowval[k] < nrows {
                    rowval.push(self.rowval[k]);
                    source_index.push(self.source_index[k]);
                }
            }
            colptr.push(rowval.len());
        }
        Self {
            nrows,
            ncols,
            source_shape: self.source_shape,
            colptr,
            rowval,
            source_index,
        }
    }

    pub fn nnz(&self) -> usize {
        self.rowval.len()
    }

    fn is_upper_triangular(&self) -> bool {
        (0..self.ncols).all(|c| {
            self.rowval[self.colptr[c]..self.colptr[c + 1]]
                .iter()
                .all(|&r| r <= c)
        })
    }

    fn check(&self, m: &DMatrix<f64>) {
        assert_eq!(
            m.shape(),
            self.source_shape,
            "matrix does not have the shape of its sparsity pattern's source"
        );
    }

    /// The stored values of `m`, in CSC order.
    pub fn gather(&self, m: &DMatrix<f64>, out: &mut [f64]) {
        self.check(m);
        let data = m.as_slice();
        for (o, &i) in out.iter_mut().zip(&self.source_index) {
            *o = data[i];
        }
    }

    fn csc(&self, m: &DMatrix<f64>) -> CscMatrix<f64> {
        let mut nzval = vec![0.0; self.nnz()];
        self.gather(m, &mut nzval);
        CscMatrix::new(
            self.nrows,
            self.ncols,
            self.colptr.clone(),
            self.rowval.clone(),
            nzval,
        )
    }

    /// The leading block of a dense source, densely.
    fn dense_block(&self, m: &DMatrix<f64>) -> DMatrix<f64> {
        self.check(m);
        m.view((0, 0), (self.nrows, self.ncols)).into_owned()
    }
}

/// How many solves a [`Qp`] has had answered by each method since it was
/// built ([`Qp::solves`]). The benches report it; the no-allocation test of
/// the control steps uses it to tell clarabel's own allocations from ours:
/// clarabel 0.11 allocates once per solve, on its side (`solve` resets its
/// "solve" timer, which drops the nested timer map of "IP iteration", and the
/// first sub-timer started in it allocates that map again: `timers.rs`,
/// `SubTimersMap::start_subtimer`; the timers cannot be switched off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct QpSolves {
    pub unconstrained: u64,
    pub active_set: u64,
    pub interior_point: u64,
}

impl QpSolves {
    /// Those answered by `method`.
    pub fn by(&self, method: QpMethod) -> u64 {
        match method {
            QpMethod::Unconstrained => self.unconstrained,
            QpMethod::ActiveSet => self.active_set,
            QpMethod::InteriorPoint => self.interior_point,
        }
    }

    fn count(&mut self, method: QpMethod) {
        match method {
            QpMethod::Unconstrained => self.unconstrained += 1,
            QpMethod::ActiveSet => self.active_set += 1,
            QpMethod::InteriorPoint => self.interior_point += 1,
        }
    }
}

impl std::ops::Add for QpSolves {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            unconstrained: self.unconstrained + o.unconstrained,
            active_set: self.active_set + o.active_set,
            interior_point: self.interior_point + o.interior_point,
        }
    }
}

impl std::ops::Sub for QpSolves {
    type Output = Self;
    /// The solves made between two readings (`later - earlier`).
    fn sub(self, o: Self) -> Self {
        Self {
            unconstrained: self.unconstrained - o.unconstrained,
            active_set: self.active_set - o.active_set,
            interior_point: self.interior_point - o.interior_point,
        }
    }
}

/// Which method answered a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpMethod {
    /// The unconstrained optimum (no limit active, or no constraints).
    Unconstrained,
    /// The dual active-set method.
    ActiveSet,
    /// clarabel's interior-point method.
    InteriorPoint,
}

/// Outcome of one QP solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpOutcome {
    /// The solution is usable (a verified active-set answer, clarabel's
    /// `Solved` or `AlmostSolved`, and finite).
    pub solved: bool,
    /// Iterations of the method that answered: changes of active set, or
    /// interior-point iterations (0 for the unconstrained optimum).
    pub iterations: u32,
    pub method: QpMethod,
}

enum Backend {
    Clarabel(Box<DefaultSolver<f64>>),
    /// No constraints: z = −P⁻¹q by a Cholesky factor of P.
    Unconstrained {
        chol: Cholesky<f64, Dyn>,
        q: Vec<f64>,
        z: DVector<f64>,
    },
}

/// The unconstrained optimum z = −P⁻¹q, by a Cholesky factor of the P
/// given at set-up. When it keeps every constraint it is the QP's optimum
/// (the optimum of a relaxation that is feasible is optimal, and P is
/// positive definite, so it is the only one): clarabel is then not called.
/// Most control steps have no active limit, so most solves are this one.
struct FreeOptimum {
    chol: Cholesky<f64, Dyn>,
    z: DVector<f64>,
    /// A z.
    az: Vec<f64>,
    /// For the solves where a limit is active, on the same factor.
    active: ActiveSet,
}

impl FreeOptimum {
    /// The factor of a new P, in the storage of the old one (no allocation);
    /// `None` if P is not positive definite.
    fn refactor(self, pattern: &SparsePattern, p: &DMatrix<f64>) -> Option<Self> {
        pattern.check(p);
        let mut m = self.chol.unpack_dirty();
        m.copy_from(&p.view((0, 0), (pattern.nrows, pattern.ncols)));
        let mut active = self.active;
        active.forget_factor();
        Some(Self {
            chol: Cholesky::new(m)?,
            active,
            ..self
        })
    }
}

/// A QP built once; per solve only the values of q, b (and, where the
/// caller changes them, P and A) are replaced.
pub struct Qp {
    backend: Backend,
    /// `None` without a positive definite P (for good, once a new P is not).
    free: Option<FreeOptimum>,
    /// Which method answered the last solve.
    answered: QpMethod,
    /// How often each method has answered.
    solves: QpSolves,
    p_pattern: SparsePattern,
    a_pattern: SparsePattern,
    // clarabel's update functions take owned vectors (its slice impl is unsized).
    scratch_p: Vec<f64>,
    scratch_a: Vec<f64>,
    scratch_q: Vec<f64>,
    scratch_b: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum QpError {
    #[error("the QP could not be set up: {0}")]
    Setup(String),
    #[error("the Hessian of an unconstrained QP is not positive definite")]
    NotConvex,
}

impl Qp {
    /// `p` is symmetric (only its upper triangle under `p_pattern` is read),
    /// `a` has one row per constraint `aᵢᵀz ≤ bᵢ`; both may be larger
    /// sources whose leading blocks the patterns select (then q and b are
    /// the leading parts of their vectors, see [`Qp::set_q`]).
    pub fn new(
        p: &DMatrix<f64>,
        p_pattern: SparsePattern,
        q: &[f64],
        a: &DMatrix<f64>,
        a_pattern: SparsePattern,
        b: &[f64],
    ) -> Result<Self, QpError> {
        p_pattern.check(p);
        a_pattern.check(a);
        if !p_pattern.is_upper_triangular() {
            return Err(QpError::Setup("P pattern must be upper triangular".into()));
        }
        let (n, m) = (p_pattern.ncols, a_pattern.nrows);
        if a_pattern.ncols != n || p_pattern.nrows != n {
            return Err(QpError::Setup(format!(
                "P is {}x{}, A is {}x{}",
                p_pattern.nrows, n, m, a_pattern.ncols
            )));
        }
        let (q, b) = (&q[..n], &b[..m]);
        let backend = if m == 0 {
            Backend::Unconstrained {
                chol: Cholesky::new(p_pattern.dense_block(p)).ok_or(QpError::NotConvex)?,
                q: q.to_vec(),
                z: DVector::zeros(n),
            }
        } else {
            let settings = DefaultSettings {
                verbose: false,
                presolve_enable: false,
                input_sparse_dropzeros: false,
                max_iter: 100,
                // A third of the solve time on these small, strictly convex
                // QPs and no fewer iterations; the termination test is on
                // the true residuals either way, so a `Solved` is as accurate.
                iterative_refinement_enable: false,
                // clarabel's 1e-8 tolerances stay: 1e-6 or 1e-7 would save
                // one or two of the 6–10 iterations, but leave the weakly
                // weighted yaw torque 1e-4 (1e-5) N·m off the optimum.
                ..DefaultSettings::default()
            };
            let cones = [NonnegativeConeT(m)];
            let solver =
                DefaultSolver::new(&p_pattern.csc(p), q, &a_pattern.csc(a), b, &cones, settings)
                    .map_err(|e| QpError::Setup(e.to_string()))?;
            Backend::Clarabel(Box::new(solver))
        };
        let mut scratch_a = vec![0.0; a_pattern.nnz()];
        a_pattern.gather(a, &mut scratch_a);
        let free = match &backend {
            Backend::Clarabel(_) => Cholesky::new(p_pattern.dense_block(p)).map(|chol| {
                let mut active = ActiveSet::new(n, m);
                active.set_a(&a_pattern.colptr, &a_pattern.rowval, &scratch_a);
                FreeOptimum {
                    chol,
                    z: DVector::zeros(n),
                    az: vec![0.0; m],
                    active,
                }
            }),
            Backend::Unconstrained { .. } => None,
        };
        Ok(Self {
            backend,
            free,
            answered: QpMethod::Unconstrained,
            solves: QpSolves::default(),
            scratch_p: vec![0.0; p_pattern.nnz()],
            // The current values of A, for the check of the free optimum.
            scratch_a,
            scratch_q: q.to_vec(),
            scratch_b: b.to_vec(),
            p_pattern,
            a_pattern,
        })
    }

    /// New q; a longer slice is cut to the QP's variables.
    pub fn set_q(&mut self, q: &[f64]) {
        let q = &q[..self.p_pattern.ncols];
        match &mut self.backend {
            Backend::Clarabel(s) => {
                self.scratch_q.copy_from_slice(q);
                s.update_q(&self.scratch_q).expect(UPDATE);
            }
            Backend::Unconstrained { q: own, .. } => own.copy_from_slice(q),
        }
    }

    /// New b; a longer slice is cut to the QP's constraints.
    pub fn set_b(&mut self, b: &[f64]) {
        let b = &b[..self.a_pattern.nrows];
        if let Backend::Clarabel(s) = &mut self.backend {
            self.scratch_b.copy_from_slice(b);
            s.update_b(&self.scratch_b).expect(UPDATE);
        }
    }

    /// New values of P (the source) on the pattern given at set-up.
    pub fn set_p(&mut self, p: &DMatrix<f64>) {
        match &mut self.backend {
            Backend::Clarabel(s) => {
                self.p_pattern.gather(p, &mut self.scratch_p);
                s.update_P(&self.scratch_p).expect(UPDATE);
                self.free = self
                    .free
                    .take()
                    .and_then(|f| f.refactor(&self.p_pattern, p));
            }
            Backend::Unconstrained { chol, .. } => {
                // A P that lost definiteness keeps the last good factor.
                if let Some(c) = Cholesky::new(self.p_pattern.dense_block(p)) {
                    *chol = c;
                }
            }
        }
    }

    /// New values of A (the source) on the pattern given at set-up.
    pub fn set_a(&mut self, a: &DMatrix<f64>) {
        if let Backend::Clarabel(s) = &mut self.backend {
            self.a_pattern.gather(a, &mut self.scratch_a);
            s.update_A(&self.scratch_a).expect(UPDATE);
            if let Some(f) = &mut self.free {
                let p = &self.a_pattern;
                f.active.set_a(&p.colptr, &p.rowval, &self.scratch_a);
            }
        }
    }

    pub fn solve(&mut self) -> QpOutcome {
        let outcome = self.solve_by_any();
        self.answered = outcome.method;
        self.solves.count(outcome.method);
        outcome
    }

    /// How many solves each method has answered since the QP was built.
    pub fn solves(&self) -> QpSolves {
        self.solves
    }

    fn solve_by_any(&mut self) -> QpOutcome {
        if let Some(f) = &mut self.free {
            for (zi, qi) in f.z.iter_mut().zip(&self.scratch_q) {
                *zi = -qi;
            }
            f.chol.solve_mut(&mut f.z);
            let p = &self.a_pattern;
            f.az.fill(0.0);
            for c in 0..p.ncols {
                for k in p.colptr[c]..p.colptr[c + 1] {
                    f.az[p.rowval[k]] += self.scratch_a[k] * f.z[c];
                }
            }
            if f.z.iter().all(|v| v.is_finite())
                && f.az.iter().zip(&self.scratch_b).all(|(az, b)| az <= b)
            {
                return QpOutcome {
                    solved: true,
                    iterations: 0,
                    method: QpMethod::Unconstrained,
                };
            }
            if let Some(iterations) = f.active.solve(&f.chol, &self.scratch_q, &self.scratch_b) {
                return QpOutcome {
                    solved: true,
                    iterations,
                    method: QpMethod::ActiveSet,
                };
            }
        }
        match &mut self.backend {
            Backend::Clarabel(s) => {
                s.solve();
                let sol = &s.solution;
                let ok = matches!(
                    sol.status,
                    SolverStatus::Solved | SolverStatus::AlmostSolved
                );
                QpOutcome {
                    solved: ok && sol.x.iter().all(|v| v.is_finite()),
                    iterations: sol.iterations,
                    method: QpMethod::InteriorPoint,
                }
            }
            Backend::Unconstrained { chol, q, z } => {
                for (zi, qi) in z.iter_mut().zip(q.iter()) {
                    *zi = -qi;
                }
                chol.solve_mut(z);
                QpOutcome {
                    solved: z.iter().all(|v| v.is_finite()),
                    iterations: 0,
                    method: QpMethod::Unconstrained,
                }
            }
        }
    }

    /// The solution of the last [`Qp::solve`].
    pub fn z(&self) -> &[f64] {
        match (&self.backend, &self.free, self.answered) {
            (Backend::Unconstrained { z, .. }, ..) => z.as_slice(),
            (_, Some(f), QpMethod::Unconstrained) => f.z.as_slice(),
            (_, Some(f), QpMethod::ActiveSet) => f.active.z(),
            (Backend::Clarabel(s), ..) => &s.solution.x,
        }
    }
}

/// Updates only fail on a length or pattern mismatch: a bug in this crate.
const UPDATE: &str = "QP data update with the dimensions fixed at set-up";

#[cfg(test)]
mod tests;
