//! `report.md`: the thesis's tables re-made from a run's `metrics.json`, the
//! thesis's own figures beside ours, per-service timing, and a discussion
//! whose every number is computed from the data.

use anyhow::{Context, Result};
use quadmpc_model::AttitudeCoefficients;
use shared_types::outputs::{AttitudeMetrics, RunMetrics, TrackingMetrics};
use shared_types::{ControllerKind, thesis};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Reads `DIR/metrics.json` and writes `DIR/report.md`.
pub fn write(dir: &Path) -> Result<PathBuf> {
    let path = dir.join("metrics.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let metrics: RunMetrics = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a quadmpc metrics file", path.display()))?;
    // The run's own scenario gives the vehicle the discussion speaks of, and
    // what its check warned about.
    let scenario = std::fs::read_to_string(dir.join("scenario.toml"))
        .ok()
        .and_then(|src| {
            let s = shared_types::scenario::Scenario::parse(&src).ok()?;
            Some((s.warnings(&src), s))
        });
    let vehicle = scenario
        .as_ref()
        .map(|(_, s)| AttitudeCoefficients::new(&s.vehicle));
    let warnings: Vec<String> = scenario
        .iter()
        .flat_map(|(w, _)| w.iter().map(ToString::to_string))
        .collect();
    let mut md = render(&metrics, vehicle.as_ref());
    if !warnings.is_empty() {
        md = with_warnings(&md, &warnings);
    }
    let out = dir.join("report.md");
    std::fs::write(&out, md).with_context(|| format!("cannot write {}", out.display()))?;
    Ok(out)
}

/// Three significant decimals, readable for both 1e-3 and 1e3.
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else if a >= 100.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.4}")
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "never".into(), num)
}

fn experiment_of(flight: &str) -> &str {
    flight.split('/').next().unwrap_or(flight)
}

fn kind(name: &str) -> Option<ControllerKind> {
    ControllerKind::from_name(name)
}

/// The report with the scenario's warnings in its discussion: with them, an
/// envelope that held is no longer the whole story.
fn with_warnings(md: &str, warnings: &[String]) -> String {
    let list: Vec<String> = warnings.iter().map(|w| format!("`{w}`")).collect();
    let said = format!(
        "- The scenario asks for what the vehicle may not do (warnings of `quadmpc check`): {}.",
        list.join("; ")
    );
    let held = "- Every flight finished inside the flight envelope.";
    if md.contains(held) {
        md.replace(
            held,
            &format!("{said} Every flight still finished inside the flight envelope."),
        )
    } else {
        format!("{}\n{said}\n", md.trim_end())
    }
}

fn label(name: &str) -> String {
    kind(name).map_or_else(|| name.to_string(), |k| k.label().to_string())
}

/// The report of `m`; `vehicle` (the run's attitude coefficients) lets the
/// discussion say why LMPC and NMPC agree or differ.
pub fn render(m: &RunMetrics, vehicle: Option<&AttitudeCoefficients>) -> String {
    let mut s = String::new();
    let flights = m.tracking.len() + m.attitude.len();
    let _ = writeln!(s, "# quadmpc report — scenario `{}`\n", m.scenario);
    let _ = writeln!(
        s,
        "Started {} · mode {} · {} flights · wall time {} s{}\n",
        m.started,
        m.mode,
        flights,
        num(m.wall_s),
        if m.complete {
            ""
        } else {
            " · **incomplete run** (interrupted or ended on an error)"
        }
    );
    let _ = writeln!(
        s,
        "Frames: world z up; angles in rad, positions in m (docs/conventions.md). \
         The thesis's figures are set beside ours where it gives them. Its tracking RMSE and IAE \
         are given in \"%\" with no stated base, so they cannot be converted to metres: compare \
         the ordering, not the values. Its effort is the signed |∫U dt|, which cancels by symmetry; \
         we report ∫|U|dt and ∫U²dt and show the signed figure beside it.\n"
    );
    attitude_section(&mut s, &m.attitude);
    tracking_section(&mut s, &m.tracking);
    services_section(&mut s, m);
    events_section(&mut s, m);
    discussion(&mut s, m, vehicle);
    s
}

fn attitude_section(s: &mut String, rows: &[AttitudeMetrics]) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Attitude-only tests (thesis Tables 5.1–5.5)\n");
    let mut families: BTreeMap<&str, Vec<&AttitudeMetrics>> = BTreeMap::new();
    for r in rows {
        families
            .entry(experiment_of(&r.flight))
            .or_default()
            .push(r);
    }
    for (family, rows) in families {
        // Controllers of one family may fly other horizons (SPEC §4: NMPC Np 20).
        let mut groups: Vec<(String, Vec<String>)> = Vec::new();
        for r in &rows {
            let text = format!("Ts {} s, Np {}, Nc {}", num(r.ts_s), r.np, r.nc);
            let who = label(&r.controller);
            match groups.iter_mut().find(|(t, _)| *t == text) {
                Some((_, names)) if !names.contains(&who) => names.push(who),
                Some(_) => {}
                None => groups.push((text, vec![who])),
            }
        }
        let settings = match groups.as_slice() {
            [(text, _)] => text.clone(),
            _ => groups
                .iter()
                .map(|(t, names)| format!("{t} ({})", names.join(", ")))
                .collect::<Vec<_>>()
                .join("; "),
        };
        let thesis_settings = rows
            .iter()
            .all(|r| (r.ts_s - 0.1).abs() < 1e-12 && r.np == 20 && r.nc == 3);
        let _ = writeln!(
            s,
            "### `{family}` — {settings}{}\n",
            if thesis_settings {
                " (the thesis's attitude settings)"
            } else {
                " (not the thesis's settings: its figures are shown for orientation only)"
            }
        );
        for test in ["step", "sine"] {
            let rows: Vec<_> = rows.iter().filter(|r| r.test == test).collect();
            if rows.is_empty() {
                continue;
            }
            if test == "step" {
                let _ = writeln!(
                    s,
                    "**1 rad step on roll, pitch and yaw at once** — overshoot (%) and 2 % settling time (s), ours | thesis\n"
                );
                let _ = writeln!(
                    s,
                    "| controller | overshoot φ | θ | ψ | settling φ | θ | ψ | rise φ (s) | RMSE φ, θ, ψ (rad) | solve median / p99 (µs) |"
                );
                let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
                for r in &rows {
                    let th = kind(&r.controller).and_then(thesis::step_transient);
                    let pair = |ours: String, theirs: Option<f64>| match theirs {
                        Some(t) => format!("{ours} \\| {}", num(t)),
                        None => ours,
                    };
                    let _ = writeln!(
                        s,
                        "| {}{} | {} | {} | {} | {} | {} | {} | {} | {}, {}, {} | {} / {} |",
                        label(&r.controller),
                        diverged_mark(r.diverged),
                        pair(num(r.overshoot_pct.roll), th.map(|t| t.overshoot_pct.roll)),
                        pair(
                            num(r.overshoot_pct.pitch),
                            th.map(|t| t.overshoot_pct.pitch)
                        ),
                        pair(num(r.overshoot_pct.yaw), th.map(|t| t.overshoot_pct.yaw)),
                        pair(opt(r.settling_s.roll), th.map(|t| t.settling_s.roll)),
                        pair(opt(r.settling_s.pitch), th.map(|t| t.settling_s.pitch)),
                        pair(opt(r.settling_s.yaw), th.map(|t| t.settling_s.yaw)),
                        opt(r.rise_s.roll),
                        num(r.rmse_rad.roll),
                        num(r.rmse_rad.pitch),
                        num(r.rmse_rad.yaw),
                        num(r.solve_us.median),
                        num(r.solve_us.p99),
                    );
                }
            } else {
                let _ = writeln!(
                    s,
                    "**Sine references on roll, pitch and yaw** — tracking RMSE (rad)\n"
                );
                let _ = writeln!(
                    s,
                    "| controller | RMSE φ | θ | ψ | solve median / p99 (µs) |"
                );
                let _ = writeln!(s, "|---|---|---|---|---|");
                for r in &rows {
                    let _ = writeln!(
                        s,
                        "| {}{} | {} | {} | {} | {} / {} |",
                        label(&r.controller),
                        diverged_mark(r.diverged),
                        num(r.rmse_rad.roll),
                        num(r.rmse_rad.pitch),
                        num(r.rmse_rad.yaw),
                        num(r.solve_us.median),
                        num(r.solve_us.p99)
                    );
                }
            }
            let _ = writeln!(s);
            let table = if test == "step" { "5.4" } else { "5.5" };
            let _ = writeln!(
                s,
                "**Control effort, {test}** (N·m·s; N²·m²·s) — ours, and the thesis's signed |∫U dt| (Table {table})\n"
            );
            let _ = writeln!(
                s,
                "| controller | ∫\\|U2\\|dt | ∫\\|U3\\|dt | ∫\\|U4\\|dt | ∫U2²dt | ∫U3²dt | ∫U4²dt | \\|∫U2 dt\\| ours \\| thesis | \\|∫U3 dt\\| ours \\| thesis | \\|∫U4 dt\\| ours \\| thesis |"
            );
            let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
            for r in &rows {
                let th = kind(&r.controller).and_then(|k| thesis::attitude_effort_signed(test, k));
                let pair = |ours: f64, theirs: Option<f64>| match theirs {
                    Some(t) => format!("{} \\| {}", num(ours), num(t)),
                    None => num(ours),
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    label(&r.controller),
                    num(r.effort_abs.u2),
                    num(r.effort_abs.u3),
                    num(r.effort_abs.u4),
                    num(r.effort_sq.u2),
                    num(r.effort_sq.u3),
                    num(r.effort_sq.u4),
                    pair(r.effort_signed_abs.u2, th.map(|t| t.u2)),
                    pair(r.effort_signed_abs.u3, th.map(|t| t.u3)),
                    pair(r.effort_signed_abs.u4, th.map(|t| t.u4)),
                );
            }
            let _ = writeln!(s);
        }
    }
}

fn diverged_mark(diverged: bool) -> &'static str {
    if diverged { " **(diverged)**" } else { "" }
}

fn tracking_section(s: &mut String, rows: &[TrackingMetrics]) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Trajectory tracking (thesis Tables 5.7–5.17)\n");
    let mut by_traj: BTreeMap<&str, Vec<&TrackingMetrics>> = BTreeMap::new();
    for r in rows {
        by_traj.entry(r.trajectory.as_str()).or_default().push(r);
    }
    for (traj, rows) in by_traj {
        let _ = writeln!(s, "### {traj}\n");
        let _ = writeln!(
            s,
            "| controller | σ (rad) | feed-fwd | RMSE x, y, z (m) | thesis RMSE x, y, z (\"%\") | IAE x, y, z (m·s) | max error x, y, z (m) | torque at limit U2, U3, U4 | ∫\\|U1\\|dt (N·s) | missed ticks |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
        for r in rows {
            let th = kind(&r.controller)
                .filter(|_| r.disturbance_sigma_rad == 0.0 && !r.position_feedforward)
                .and_then(|k| thesis::tracking_rmse_pct(traj, k));
            let _ = writeln!(
                s,
                "| {}{} | {} | {} | {}, {}, {} | {} | {}, {}, {} | {}, {}, {} | {}, {}, {} | {} | {} |",
                label(&r.controller),
                diverged_mark(r.diverged),
                num(r.disturbance_sigma_rad),
                if r.position_feedforward { "yes" } else { "no" },
                num(r.rmse_m.x),
                num(r.rmse_m.y),
                num(r.rmse_m.z),
                th.map_or_else(
                    || "—".into(),
                    |t| format!("{}, {}, {}", num(t.x), num(t.y), num(t.z))
                ),
                num(r.iae_m_s.x),
                num(r.iae_m_s.y),
                num(r.iae_m_s.z),
                num(r.max_err_m.x),
                num(r.max_err_m.y),
                num(r.max_err_m.z),
                pct(r.torque_sat_frac.u2),
                pct(r.torque_sat_frac.u3),
                pct(r.torque_sat_frac.u4),
                num(r.effort_abs.u1),
                r.missed_ticks,
            );
        }
        let _ = writeln!(s);
    }
}

fn pct(frac: f64) -> String {
    format!("{:.1} %", 100.0 * frac)
}

fn services_section(s: &mut String, m: &RunMetrics) {
    if m.services.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Per-service compute time\n");
    let _ = writeln!(
        s,
        "Each service measures its own compute time per message (µs, median / p99 / max); \
         `ticks/s` is the graph's throughput, `IPC share` the part of a tick not spent computing in a service.\n"
    );
    let _ = writeln!(
        s,
        "| flight | trajectory | position-pid | attitude-mpc | plant | estimator | ticks/s | IPC share |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for f in &m.services {
        let cell = |name: &str| {
            f.services.get(name).map_or_else(
                || "—".into(),
                |sv| {
                    format!(
                        "{} / {} / {}",
                        num(sv.compute_us.median),
                        num(sv.compute_us.p99),
                        num(sv.compute_us.max)
                    )
                },
            )
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            f.flight,
            cell("trajectory"),
            cell("position-pid"),
            cell("attitude-mpc"),
            cell("plant"),
            cell("estimator"),
            num(f.ticks_per_s),
            pct(f.ipc_share),
        );
    }
    let _ = writeln!(s);
}

fn events_section(s: &mut String, m: &RunMetrics) {
    if m.events.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Events\n");
    let _ = writeln!(
        s,
        "| flight | at (s) | kind | from | to | missed ticks | recovered | handover (ms) | detail |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for e in &m.events {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            e.flight,
            num(e.at_s),
            e.kind,
            e.from,
            e.to,
            e.missed_ticks,
            if e.recovered { "yes" } else { "no" },
            e.handover_ms.map_or_else(|| "—".into(), num),
            e.detail
        );
    }
    let _ = writeln!(s);
}

/// Horizontal RMSE, the quantity the thesis's ordering is about.
fn xy_rmse(r: &TrackingMetrics) -> f64 {
    r.rmse_m.x.hypot(r.rmse_m.y)
}

fn discussion(s: &mut String, m: &RunMetrics, vehicle: Option<&AttitudeCoefficients>) {
    let _ = writeln!(s, "## Discussion (computed from the numbers above)\n");
    let nominal = |r: &&TrackingMetrics| {
        r.disturbance_sigma_rad == 0.0 && !r.position_feedforward && !r.diverged
    };
    let mut trajectories: Vec<&str> = m.tracking.iter().map(|r| r.trajectory.as_str()).collect();
    trajectories.sort_unstable();
    trajectories.dedup();
    for traj in &trajectories {
        let get = |k: ControllerKind, pred: &dyn Fn(&&TrackingMetrics) -> bool| {
            m.tracking
                .iter()
                .filter(|r| r.trajectory == *traj && r.controller == k.name())
                .find(|r| pred(r))
                .map(xy_rmse)
        };
        let (l, f, n) = (
            get(ControllerKind::Lmpc, &nominal),
            get(ControllerKind::FblLmpc, &nominal),
            get(ControllerKind::Nmpc, &nominal),
        );
        if let (Some(l), Some(f), Some(n)) = (l, f, n) {
            let holds = n <= f && f < l;
            let _ = writeln!(
                s,
                "- **{traj}**, no disturbance: horizontal RMSE LMPC {} m, FBL+LMPC {} m, NMPC {} m. \
                 The thesis's ordering NMPC ≤ FBL+LMPC < LMPC {}. The spread between the best and the worst is {} % of the worst.",
                num(l),
                num(f),
                num(n),
                if holds {
                    "**holds**"
                } else {
                    "**does not hold** here"
                },
                num(100.0 * (l.max(f).max(n) - l.min(f).min(n))
                    / l.max(f).max(n).max(f64::MIN_POSITIVE)),
            );
        }
        // Outer-loop share: the feed-forward column against the plain one.
        let mut ff_parts = Vec::new();
        for k in ControllerKind::MPC {
            let plain = get(k, &nominal);
            let ff = get(k, &|r: &&TrackingMetrics| {
                r.disturbance_sigma_rad == 0.0 && r.position_feedforward && !r.diverged
            });
            if let (Some(p), Some(f)) = (plain, ff) {
                ff_parts.push(format!(
                    "{} {} → {} m ({} %)",
                    k.label(),
                    num(p),
                    num(f),
                    num(100.0 * (f - p) / p.max(f64::MIN_POSITIVE))
                ));
            }
        }
        if !ff_parts.is_empty() {
            let _ = writeln!(
                s,
                "- **{traj}**, feed-forward of the path's velocity and acceleration into the position loop: \
                 horizontal RMSE {} — that share of the error is the outer loop's lag, not the attitude controller's.",
                ff_parts.join("; ")
            );
        }
        // Disturbance sensitivity per controller: RMSE ratio disturbed / plain.
        let mut sens = Vec::new();
        let mut ratio: BTreeMap<&str, f64> = BTreeMap::new();
        for k in ControllerKind::MPC {
            let plain = get(k, &nominal);
            let dist = m
                .tracking
                .iter()
                .filter(|r| {
                    r.trajectory == *traj
                        && r.controller == k.name()
                        && r.disturbance_sigma_rad > 0.0
                        && !r.position_feedforward
                })
                .max_by(|a, b| a.disturbance_sigma_rad.total_cmp(&b.disturbance_sigma_rad));
            if let (Some(p), Some(d)) = (plain, dist) {
                if d.diverged {
                    ratio.insert(k.name(), f64::INFINITY);
                    sens.push(format!(
                        "{} diverged at σ = {} rad",
                        k.label(),
                        num(d.disturbance_sigma_rad)
                    ));
                } else {
                    let r = xy_rmse(d) / p.max(f64::MIN_POSITIVE);
                    ratio.insert(k.name(), r);
                    sens.push(format!(
                        "{} {} m → {} m (×{}) at σ = {} rad",
                        k.label(),
                        num(p),
                        num(xy_rmse(d)),
                        num(r),
                        num(d.disturbance_sigma_rad)
                    ));
                }
            }
        }
        if !sens.is_empty() {
            let verdict = match (ratio.get("lmpc"), ratio.get("fbl-lmpc"), ratio.get("nmpc")) {
                (Some(l), Some(f), Some(n)) => format!(
                    " The thesis's \"LMPC and FBL+LMPC degrade more than NMPC\" **{}** in RMSE \
                     (largest gap to NMPC: {} % of the undisturbed RMSE).",
                    if l > n && f > n {
                        "holds"
                    } else {
                        "does not hold"
                    },
                    num(100.0 * (l.max(*f) - n).abs())
                ),
                _ => String::new(),
            };
            let _ = writeln!(
                s,
                "- **{traj}** under the angle disturbance: {}.{verdict}",
                sens.join("; ")
            );
        }
    }
    // Torque saturation under disturbance, per controller over every path.
    let mut sat: BTreeMap<&str, (f64, usize)> = BTreeMap::new();
    for r in m.tracking.iter().filter(|r| r.disturbance_sigma_rad > 0.0) {
        let worst = r
            .torque_sat_frac
            .u2
            .max(r.torque_sat_frac.u3)
            .max(r.torque_sat_frac.u4);
        let e = sat.entry(r.controller.as_str()).or_default();
        e.0 = e.0.max(worst);
        e.1 += 1;
    }
    if !sat.is_empty() {
        let parts: Vec<String> = sat
            .iter()
            .map(|(c, (worst, n))| {
                format!(
                    "{} up to {} of the ticks ({n} flights)",
                    label(c),
                    pct(*worst)
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "- Under the angle disturbance a torque sits at its limit for: {}. \
             Share above 5 % is chattering against the limits that RMSE alone does not show \
             (per-flight shares in the tracking tables).",
            parts.join("; ")
        );
    }
    let diverged: Vec<String> = m
        .tracking
        .iter()
        .filter(|r| r.diverged)
        .map(|r| {
            format!(
                "`{}` ({})",
                r.flight,
                r.diagnosis.as_deref().unwrap_or("no diagnosis")
            )
        })
        .chain(m.attitude.iter().filter(|r| r.diverged).map(|r| {
            format!(
                "`{}` ({})",
                r.flight,
                r.diagnosis.as_deref().unwrap_or("no diagnosis")
            )
        }))
        .collect();
    if diverged.is_empty() {
        let _ = writeln!(s, "- Every flight finished inside the flight envelope.");
    } else {
        let _ = writeln!(s, "- Diverged: {}.", diverged.join(", "));
    }
    if let Some(c) = vehicle {
        model_remark(s, m, c);
    }
}

/// How far LMPC (hover linearisation) and NMPC are apart on the attitude
/// steps, and the coupling coefficients of the run's vehicle that explain it.
fn model_remark(s: &mut String, m: &RunMetrics, c: &AttitudeCoefficients) {
    let rmse = |r: &AttitudeMetrics| {
        (r.rmse_rad.roll.powi(2) + r.rmse_rad.pitch.powi(2) + r.rmse_rad.yaw.powi(2)).sqrt()
    };
    let mut gaps = Vec::new();
    for l in m
        .attitude
        .iter()
        .filter(|r| r.test == "step" && r.controller == ControllerKind::Lmpc.name())
    {
        let experiment = experiment_of(&l.flight);
        let nmpc = m.attitude.iter().find(|r| {
            r.test == "step"
                && r.controller == ControllerKind::Nmpc.name()
                && experiment_of(&r.flight) == experiment
        });
        if let Some(n) = nmpc {
            gaps.push(format!(
                "`{experiment}` {} %",
                num(100.0 * (rmse(l) - rmse(n)) / rmse(n).max(f64::MIN_POSITIVE))
            ));
        }
    }
    if gaps.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "- LMPC against NMPC on the 1 rad steps (attitude RMSE, LMPC relative to NMPC): {}. \
         LMPC predicts with the hover linearisation; what it leaves out are the coupling terms \
         a1·θ̇ψ̇, a3·φ̇ψ̇, a5·φ̇θ̇ with a1 = {}, a3 = {}, a5 = {} for this vehicle (and the rotor term, Ir = {} kg·m²), \
         beside control gains 1/I of {}, {}, {} 1/(kg·m²).",
        gaps.join(", "),
        num(c.a1),
        num(c.a3),
        num(c.a5),
        num(c.a2 / c.b1),
        num(c.b1),
        num(c.b2),
        num(c.b3),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::outputs::{Rpy, Xyz};

    fn tracking(ctrl: &str, rmse: f64, ff: bool) -> TrackingMetrics {
        TrackingMetrics {
            flight: format!("tracking/circle/{ctrl}{}", if ff { "/ff" } else { "" }),
            trajectory: "circle".into(),
            controller: ctrl.into(),
            position_feedforward: ff,
            rmse_m: Xyz {
                x: rmse,
                y: rmse,
                z: 0.01,
            },
            ts_s: 0.01,
            np: 30,
            nc: 6,
            complete: true,
            ..Default::default()
        }
    }

    #[test]
    fn report_numbers_are_those_of_the_metrics() {
        let mut m = RunMetrics::new("unit", "lock-step");
        m.tracking = vec![
            tracking("lmpc", 0.3123, false),
            tracking("fbl-lmpc", 0.2234, false),
            tracking("nmpc", 0.1345, false),
            tracking("nmpc", 0.0456, true),
        ];
        m.attitude = vec![AttitudeMetrics {
            flight: "attitude-thesis/step/lmpc".into(),
            test: "step".into(),
            controller: "lmpc".into(),
            overshoot_pct: Rpy {
                roll: 12.34,
                pitch: 5.678,
                yaw: 0.0,
            },
            ts_s: 0.1,
            np: 20,
            nc: 3,
            ..Default::default()
        }];
        let md = render(&m, None);
        for v in ["0.3123", "0.2234", "0.1345", "0.0456", "12.340", "5.678"] {
            assert!(md.contains(v), "{v} missing from the report");
        }
        // Thesis figures are beside ours.
        assert!(md.contains("54.900"), "thesis LMPC roll overshoot");
        assert!(md.contains("0.4164"), "thesis LMPC circle RMSE x");
        assert!(md.contains("**holds**"));
        assert!(md.contains("feed-forward"));
    }

    #[test]
    fn broken_ordering_is_reported_as_such() {
        let mut m = RunMetrics::new("unit", "lock-step");
        m.tracking = vec![
            tracking("lmpc", 0.1, false),
            tracking("fbl-lmpc", 0.2, false),
            tracking("nmpc", 0.3, false),
        ];
        assert!(render(&m, None).contains("**does not hold** here"));
    }
}
