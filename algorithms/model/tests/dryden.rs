//! The Dryden turbulence checked as docs/robustness.md, 'Dryden turbulence'
//! defines it: the one-sided PSD (per rad/s) of a long draw, by Welch's
//! method, against Φ_u, Φ_v and Φ_w, within ±10 % averaged over octave bands
//! across the decade [V/L, 10·V/L] of each axis.

use quadmpc_model::{Dryden, DrydenScales};
use shared_types::scenario::{Turbulence, TurbulenceIntensity};
use std::f64::consts::PI;

const MEAN_WIND_M_S: [f64; 3] = [5.0, 0.0, 0.0];

fn turbulence(seed: u64) -> Turbulence {
    Turbulence {
        intensity: Some(TurbulenceIntensity::Moderate),
        w20_m_s: None,
        altitude_m: Some(3.0),
        seed,
    }
}

/// `n` samples of `[u, v, w]` on steps of `step_s`.
fn draw(seed: u64, step_s: f64, n: usize) -> (DrydenScales, Vec<[f64; 3]>) {
    let mut d = Dryden::new(&turbulence(seed), MEAN_WIND_M_S, 0.0, step_s);
    let series = (0..n)
        .map(|_| {
            let c = d.components();
            d.step();
            c
        })
        .collect();
    (*d.scales(), series)
}

/// Φ of docs/robustness.md: the first-order form for u, the second-order
/// one for v and w.
fn model_psd(axis: usize, sigma: f64, l: f64, v: f64, omega: f64) -> f64 {
    let x = (l * omega / v).powi(2);
    if axis == 0 {
        sigma * sigma * (2.0 * l / (PI * v)) / (1.0 + x)
    } else {
        sigma * sigma * (l / (PI * v)) * (1.0 + 3.0 * x) / (1.0 + x).powi(2)
    }
}

/// Welch's estimate (Hann window, half-overlapping segments of `n`
/// samples) of the one-sided PSD per rad/s at bins `bins` (ω = 2πk/(n Δt)),
/// by a direct DFT at those bins.
fn welch(x: &[f64], dt: f64, n: usize, bins: std::ops::RangeInclusive<usize>) -> Vec<f64> {
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect();
    let power: f64 = window.iter().map(|w| w * w).sum();
    let (cos, sin): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| (2.0 * PI * i as f64 / n as f64).sin_cos())
        .map(|(s, c)| (c, s))
        .unzip();
    let mut sum = vec![0.0; bins.clone().count()];
    let mut segments = 0;
    let mut start = 0;
    let mut windowed = vec![0.0; n];
    while start + n <= x.len() {
        for (i, w) in windowed.iter_mut().enumerate() {
            *w = window[i] * x[start + i];
        }
        for (s, k) in sum.iter_mut().zip(bins.clone()) {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, w) in windowed.iter().enumerate() {
                let j = (k * i) % n;
                re += w * cos[j];
                im -= w * sin[j];
            }
            *s += re * re + im * im;
        }
        segments += 1;
        start += n / 2;
    }
    // One-sided per rad/s: Φ = Δt |X|² / (π Σw²), so that ∫₀^∞ Φ dω = σ².
    sum.iter()
        .map(|s| s / segments as f64 * dt / (PI * power))
        .collect()
}

#[test]
fn the_psd_of_each_axis_matches_the_dryden_forms_over_its_decade() {
    let dt = 0.02;
    let scales = DrydenScales::new(TurbulenceIntensity::Moderate.w20_m_s(), 3.0, MEAN_WIND_M_S);
    let v = scales.airspeed_m_s;
    let longest = scales.axes.iter().map(|a| a.length_m).fold(0.0, f64::max);
    // 4000·L/V of the longest scale: at least 100·L/V for every axis.
    let n = (4000.0 * longest / v / dt) as usize;
    let (_, series) = draw(11, dt, n);
    for (axis, s) in scales.axes.iter().enumerate() {
        let x: Vec<f64> = series.iter().map(|c| c[axis]).collect();
        let lowest = v / s.length_m;
        // Segments of 50·L/V: bins 2π/(50 L/V) apart, 8 in the first octave.
        let seg = (50.0 * s.length_m / v / dt) as usize;
        let omega = |k: usize| 2.0 * PI * k as f64 / (seg as f64 * dt);
        let first = (1..).find(|&k| omega(k) >= lowest).unwrap();
        let last = (first..)
            .take_while(|&k| omega(k) <= 10.0 * lowest)
            .last()
            .unwrap();
        let estimate = welch(&x, dt, seg, first..=last);
        for (lo, hi) in [(1.0, 2.0), (2.0, 4.0), (4.0, 8.0), (8.0, 10.0)] {
            let band: Vec<usize> = (first..=last)
                .filter(|&k| omega(k) >= lo * lowest && omega(k) < hi * lowest)
                .collect();
            let mean = |f: &dyn Fn(usize) -> f64| band.iter().map(|&k| f(k)).sum::<f64>();
            let measured = mean(&|k| estimate[k - first]);
            let expected = mean(&|k| model_psd(axis, s.sigma_m_s, s.length_m, v, omega(k)));
            let ratio = measured / expected;
            assert!(
                (ratio - 1.0).abs() < 0.10,
                "axis {axis}, band [{lo}, {hi}]·V/L ({} bins): measured/model = {ratio:.3}",
                band.len()
            );
        }
    }
}

#[test]
fn on_the_plant_step_each_axis_has_its_sigma() {
    let dt = 0.001;
    let (scales, _) = draw(5, dt, 1);
    let length = scales.axes[0].length_m;
    let n = (1000.0 * length / scales.airspeed_m_s / dt) as usize;
    let (_, series) = draw(5, dt, n);
    for (axis, s) in scales.axes.iter().enumerate() {
        let var = series.iter().map(|c| c[axis] * c[axis]).sum::<f64>() / n as f64;
        let ratio = var.sqrt() / s.sigma_m_s;
        assert!(
            (ratio - 1.0).abs() < 0.10,
            "axis {axis}: σ measured/model = {ratio:.3}"
        );
    }
}

#[test]
fn the_moderate_scales_at_10_ft_are_those_of_the_standard() {
    let s = DrydenScales::new(30.0 * 1852.0 / 3600.0, 1.0, [0.0; 3]);
    // h = 10 ft: σ_w = 0.1·W20, L_w = 10 ft; L_u = 10/0.18523^1.2 ft.
    let w20 = 30.0 * 1852.0 / 3600.0;
    assert!((s.axes[2].sigma_m_s - 0.1 * w20).abs() < 1e-12);
    assert!((s.axes[2].length_m - 3.048).abs() < 1e-12);
    assert!((s.axes[0].length_m / 0.3048 - 10.0 / 0.18523f64.powf(1.2)).abs() < 1e-9);
    assert!((s.axes[1].sigma_m_s - 0.1 * w20 / 0.18523f64.powf(0.4)).abs() < 1e-12);
    // Near hover the airspeed is held at 1 m/s.
    assert_eq!(s.airspeed_m_s, 1.0);
}

#[test]
fn the_seed_alone_decides_the_series() {
    let (_, a) = draw(1, 0.001, 2000);
    let (_, b) = draw(1, 0.001, 2000);
    let (_, c) = draw(2, 0.001, 2000);
    assert_eq!(a, b);
    assert_ne!(a, c);
}
