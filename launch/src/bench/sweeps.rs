//! The sweep rate: the 43 s circle of `scenarios/circle-sweep.toml` (random
//! wind, mass and inertia on the full plant), one controller, no
//! offset-free variant, flown in this process on every CPU exactly as
//! `quadmpc sweep` flies it, no telemetry kept beyond each flight's metrics.

use crate::scenario_file::CIRCLE_SWEEP_TOML;
use anyhow::{Context, Result};
use quadmpc_sweep::fly_samples;
use shared_types::outputs::BenchSweep;
use shared_types::scenario::Scenario;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// Flies `samples` samples with `controller` alone.
pub fn sweep_rate(controller: &str, samples: u32) -> Result<BenchSweep> {
    let scenario = one_controller(controller)?;
    let settings = scenario.sweep.clone().unwrap_or_default();
    let jobs = std::thread::available_parallelism().map_or(1, usize::from);
    let indices: Vec<u32> = (0..samples).collect();
    let flights = AtomicUsize::new(0);
    let started = Instant::now();
    fly_samples(
        &scenario,
        &settings,
        settings.seed,
        &indices,
        jobs,
        &AtomicBool::new(false),
        |_, rows| {
            flights.fetch_add(rows.len(), Ordering::Relaxed);
            Ok(())
        },
    )?;
    let wall_s = started.elapsed().as_secs_f64();
    let flights = flights.into_inner();
    let flights_per_s = flights as f64 / wall_s;
    Ok(BenchSweep {
        controller: controller.to_string(),
        flight_s: scenario.reference.duration_s,
        flights,
        jobs,
        wall_s,
        flights_per_s,
        flights_per_s_per_core: flights_per_s / jobs as f64,
        ten_thousand_flights_s: 10_000.0 / flights_per_s,
    })
}

fn one_controller(controller: &str) -> Result<Scenario> {
    let mut doc: toml_edit::DocumentMut = CIRCLE_SWEEP_TOML
        .parse()
        .context("circle-sweep.toml is TOML")?;
    let experiment = doc["experiments"]
        .as_array_of_tables_mut()
        .and_then(|e| e.get_mut(0))
        .context("circle-sweep.toml has an experiment")?;
    experiment["controllers"] = toml_edit::value(toml_edit::Array::from_iter([controller]));
    experiment["offset_free"] = toml_edit::value(toml_edit::Array::from_iter([false]));
    Scenario::parse(&doc.to_string())
        .map_err(|e| anyhow::anyhow!("bench sweep of {controller}: {e}"))
}
