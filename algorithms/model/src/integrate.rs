//! Numerical integration and discretisation.

use nalgebra::{DMatrix, SVector};

/// One classical Runge–Kutta step of ẋ = f(x) over `h` (input held constant).
pub fn rk4_step<const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let k1 = f(x);
    let k2 = f(&(x + k1 * (h / 2.0)));
    let k3 = f(&(x + k2 * (h / 2.0)));
    let k4 = f(&(x + k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Exact zero-order-hold discretisation of ẋ = Ax + Bu over `ts`:
/// `exp([[A, B], [0, 0]]·ts) = [[Ad, Bd], [0, I]]`.
pub fn discretise_zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, ts: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    assert_eq!(a.ncols(), n, "A must be square");
    assert_eq!(b.nrows(), n, "B must have as many rows as A");
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let e = (aug * ts).exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector1, Vector2};

    #[test]
    fn rk4_converges_at_fourth_order() {
        // ẋ = x·cos t written autonomous, state [x, t]; x = exp(sin t).
        let f = |s: &Vector2<f64>| Vector2::new(s[0] * s[1].cos(), 1.0);
        let exact = |t: f64| t.sin().exp();
        let err = |h: f64| {
            let mut s = Vector2::new(1.0, 0.0);
            let n = (2.0 / h).round() as usize;
            for _ in 0..n {
                s = rk4_step(f, &s, h);
            }
            (s[0] - exact(2.0)).abs()
        };
        let (e1, e2) = (err(0.2), err(0.1));
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.2, "observed order {order}");
    }

    #[test]
    fn rk4_is_exact_for_a_cubic() {
        let f = |s: &Vector2<f64>| Vector2::new(3.0 * s[1] * s[1], 1.0);
        let mut s = Vector2::new(0.0, 0.0);
        for _ in 0..7 {
            s = rk4_step(f, &s, 0.3);
        }
        assert!((s[0] - 2.1f64.powi(3)).abs() < 1e-12);
        let g = |s: &Vector1<f64>| Vector1::new(2.0 * s[0]);
        assert!((rk4_step(g, &Vector1::new(1.0), 1e-3)[0] - (2e-3f64).exp()).abs() < 1e-14);
    }

    #[test]
    fn zoh_of_a_double_integrator_is_exact() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 2.0]);
        let ts = 0.1;
        let (ad, bd) = discretise_zoh(&a, &b, ts);
        assert!((ad - DMatrix::from_row_slice(2, 2, &[1.0, ts, 0.0, 1.0])).norm() < 1e-12);
        assert!((bd - DMatrix::from_row_slice(2, 1, &[ts * ts, 2.0 * ts])).norm() < 1e-12);
    }
}
