//! `quadmpc sim`: fly a scenario's flights in this process (the same step
//! functions as the process graph, no IPC), print a table per flight, and
//! with `--out DIR` write the run directory (telemetry CSVs, metrics.json
//! with mode "in-process", and the scenario flown).

use crate::scenario_file;
use anyhow::{Context, Result};
use quadmpc_sim::{FlightMetrics, FlightResult, fly};
use shared_types::ControllerKind;
use shared_types::graph;
use shared_types::outputs::{
    FlightServices, RunMetrics, ServiceMetrics, TelemetryRow, rfc3339_utc, telemetry_file,
};
use shared_types::scenario::FlightPlan;
use std::path::Path;
use std::time::{Instant, SystemTime};

/// What `quadmpc sim` was asked.
pub struct SimArgs<'a> {
    /// No file: the embedded default job.
    pub scenario: Option<&'a Path>,
    /// `--set key=value` overrides of the scenario.
    pub set: &'a [String],
    /// The run directory to write (refused when it holds files).
    pub out: Option<&'a Path>,
    /// Fly only the flights whose name contains this.
    pub only: Option<&'a str>,
    /// Every flight's attitude controller instead of the scenario's.
    pub attitude: Option<ControllerKind>,
}

/// `quadmpc sim [SCENARIO] [--set K=V]… [--out DIR] [--only TEXT] [--attitude C]`.
pub fn main(args: &SimArgs) -> Result<()> {
    let (scenario, src) = scenario_file::load_with(args.scenario, args.set)?;
    let flights = scenario_file::select(&scenario, args.only)?;
    if let Some(dir) = args.out {
        scenario_file::refuse_non_empty(dir, "run directory")?;
    }
    fly_into(
        &flights,
        &scenario.name,
        &src,
        args.out,
        args.attitude,
        true,
    )
    .map(drop)
}

/// [`main`] without overrides.
pub fn main_with(
    scenario: Option<&Path>,
    out: Option<&Path>,
    only: Option<&str>,
    attitude: Option<ControllerKind>,
) -> Result<()> {
    main(&SimArgs {
        scenario,
        set: &[],
        out,
        only,
        attitude,
    })
}

/// Flies `flights` (of the scenario `name`, source `src`) in this process;
/// with `out`, writes the run directory. `table`: print a row per flight.
pub fn fly_into(
    flights: &[FlightPlan],
    name: &str,
    src: &str,
    out: Option<&Path>,
    attitude: Option<ControllerKind>,
    table: bool,
) -> Result<RunMetrics> {
    if let Some(dir) = out {
        std::fs::create_dir_all(dir.join("telemetry"))
            .with_context(|| format!("cannot create {}", dir.display()))?;
        std::fs::write(dir.join("scenario.toml"), src)
            .with_context(|| format!("cannot write {}", dir.join("scenario.toml").display()))?;
    }
    let started = Instant::now();
    let mut run = RunMetrics::new(name, "in-process");
    run.started = rfc3339_utc(SystemTime::now());
    let width = flights.iter().map(|f| f.name.len()).max().unwrap_or(0);
    if table {
        print_header(width);
    }
    for plan in flights {
        let result = fly(plan, attitude)?;
        if table {
            print_row(&result, width);
        }
        if let Some(dir) = out {
            write_telemetry(&dir.join(telemetry_file(&result.flight)), &result.telemetry)?;
        }
        add(&mut run, plan, result);
    }
    run.complete = true;
    run.wall_s = started.elapsed().as_secs_f64();
    if let Some(dir) = out {
        let path = dir.join("metrics.json");
        let json = serde_json::to_string_pretty(&run)?;
        std::fs::write(&path, json).with_context(|| format!("cannot write {}", path.display()))?;
        if table {
            crate::say!("wrote {}", dir.display());
        }
    }
    Ok(run)
}

/// One flight's results into the run's metrics.
fn add(run: &mut RunMetrics, plan: &FlightPlan, result: FlightResult) {
    run.services.push(services(&result));
    let divergence = result.divergence.as_ref().map(ToString::to_string);
    if let Some(mut r) = quadmpc_metrics::robustness(plan, &result.telemetry, divergence.as_deref())
    {
        r.controller = result.controller.name().to_string();
        run.robustness.push(r);
    }
    match result.metrics {
        FlightMetrics::Tracking(m) => run.tracking.push(m),
        FlightMetrics::Attitude(m) => run.attitude.push(m),
    }
}

fn print_header(width: usize) {
    crate::say!(
        "{:<width$} {:<12} {:>8} {:>8} {:>8} {:>8}  {:>17}  {:>6}",
        "flight",
        "controller",
        "rmse x",
        "rmse y",
        "rmse z",
        "max err",
        "at limit u2/u3/u4",
        "wall s"
    );
}

fn print_row(r: &FlightResult, width: usize) {
    let status = match &r.divergence {
        Some(d) => format!("  DIVERGED: {d}"),
        None => String::new(),
    };
    match &r.metrics {
        FlightMetrics::Tracking(m) => {
            let max = m.max_err_m.x.max(m.max_err_m.y).max(m.max_err_m.z);
            let sat = m.torque_sat_frac;
            crate::say!(
                "{:<width$} {:<12} {:>7.4}m {:>7.4}m {:>7.4}m {:>7.3}m  {:>4.0}%/{:>3.0}%/{:>3.0}%  {:>6.2}{status}",
                m.flight,
                m.controller,
                m.rmse_m.x,
                m.rmse_m.y,
                m.rmse_m.z,
                max,
                100.0 * sat.u2,
                100.0 * sat.u3,
                100.0 * sat.u4,
                r.wall_s
            );
        }
        FlightMetrics::Attitude(m) => {
            let settle = |s: Option<f64>| s.map_or("never".to_string(), |v| format!("{v:.2}s"));
            crate::say!(
                "{:<width$} {:<12} rmse {:.3}/{:.3}/{:.3} rad, overshoot {:.1}/{:.1}/{:.1} %, settling {}/{}/{}  {:>6.2}{status}",
                m.flight,
                m.controller,
                m.rmse_rad.roll,
                m.rmse_rad.pitch,
                m.rmse_rad.yaw,
                m.overshoot_pct.roll,
                m.overshoot_pct.pitch,
                m.overshoot_pct.yaw,
                settle(m.settling_s.roll),
                settle(m.settling_s.pitch),
                settle(m.settling_s.yaw),
                r.wall_s
            );
        }
    }
}

/// CSV with a header of the [`TelemetryRow`] field names (they carry units).
pub fn write_telemetry(path: &Path, rows: &[TelemetryRow]) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
    for row in rows {
        w.serialize(row)?;
    }
    w.flush()?;
    Ok(())
}

/// Per-step compute times as the process graph reports per service; all
/// steps run in this one process.
fn services(r: &FlightResult) -> FlightServices {
    let pid = std::process::id();
    let ticks = r.telemetry.len() as u64;
    let mut computing_s = 0.0;
    let services = graph::LOOP
        .iter()
        .map(|node| {
            let samples: Vec<f64> = r.telemetry.iter().map(node.compute_us).collect();
            computing_s += samples.iter().sum::<f64>() * 1e-6;
            let m = ServiceMetrics {
                pid,
                messages: ticks,
                compute_us: quadmpc_metrics::percentiles(&samples),
                rejected: 0,
                lost: 0,
            };
            (node.service.name().to_string(), m)
        })
        .collect();
    FlightServices {
        flight: r.flight.clone(),
        services,
        ticks_per_s: if r.wall_s > 0.0 {
            ticks as f64 / r.wall_s
        } else {
            0.0
        },
        // No IPC here: the share is the loop's own bookkeeping (telemetry, sensors).
        ipc_share: if r.wall_s > 0.0 {
            (1.0 - computing_s / r.wall_s).max(0.0)
        } else {
            0.0
        },
        placement: "in-process".into(),
        ..Default::default()
    }
}
