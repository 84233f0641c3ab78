//! One sample: the scenario its draws make, every flight of it in this
//! process, and one row per flight. Samples fly in parallel on a rayon pool;
//! each sample's flights fly one after another on one worker, so a pair
//! meets the same machine load as nearly as a sweep can arrange.

use quadmpc_sim::{FlightResult, SimError, fly};
use rayon::prelude::*;
use shared_types::ControllerKind;
use shared_types::outputs::TelemetryRow;
use shared_types::scenario::{Draw, FlightPlan, Parameter, Scenario, ScenarioError, SweepSettings};
use shared_types::sweep::SweepRow;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("sample {sample}: its draws make an invalid scenario: {error}")]
    Draw { sample: u32, error: ScenarioError },
    #[error("sample {sample}: {source}")]
    Flight { sample: u32, source: SimError },
    #[error("sample {sample}: {message}")]
    Record { sample: u32, message: String },
    #[error("cannot start {jobs} workers: {message}")]
    Pool { jobs: usize, message: String },
}

/// Sample `index` of a sweep: its draws and the scenario they make.
#[derive(Debug, Clone)]
pub struct Sample {
    pub index: u32,
    pub draw: Draw,
    pub scenario: Scenario,
}

impl Sample {
    pub fn new(
        scenario: &Scenario,
        settings: &SweepSettings,
        seed: u64,
        index: u32,
    ) -> Result<Self, SweepError> {
        let draw = crate::draw(settings, seed, index);
        let drawn = draw.apply(scenario);
        // A validated [sweep] keeps every end of every range valid one at a
        // time; two at once may still not be.
        drawn.validate().map_err(|e| SweepError::Draw {
            sample: index,
            error: e.located(""),
        })?;
        Ok(Self {
            index,
            draw,
            scenario: drawn,
        })
    }

    /// Flies every flight of the sample; one row each, in flight order.
    pub fn fly(&self) -> Result<Vec<SweepRow>, SweepError> {
        self.scenario
            .flights()
            .iter()
            .map(|plan| {
                let result = fly(plan, None).map_err(|source| SweepError::Flight {
                    sample: self.index,
                    source,
                })?;
                Ok(self.row(plan, &Flown::in_process(plan, &result)))
            })
            .collect()
    }

    /// What one flight of the sample came to.
    pub fn row(&self, plan: &FlightPlan, flown: &Flown) -> SweepRow {
        let rows = flown.telemetry;
        let o = quadmpc_metrics::outcome(plan, rows, flown.diagnosis.as_deref());
        let sat = quadmpc_metrics::torque_saturation(plan, rows);
        let d = |p| self.draw.get(p);
        SweepRow {
            sample: self.index,
            case: plan.case(),
            controller: flown.controller.name().to_string(),
            mass_scale: d(Parameter::MassScale),
            inertia_scale: d(Parameter::InertiaScale),
            payload_kg: d(Parameter::PayloadKg),
            payload_at_s: d(Parameter::PayloadAtS),
            wind_speed_m_s: d(Parameter::WindSpeed),
            wind_direction_rad: d(Parameter::WindDirection),
            turbulence_w20_m_s: d(Parameter::TurbulenceW20),
            gust_at_s: d(Parameter::GustAtS),
            push_at_s: d(Parameter::PushAtS),
            push_scale: d(Parameter::PushScale),
            start_roll_rad: d(Parameter::StartRoll),
            start_pitch_rad: d(Parameter::StartPitch),
            noise_seed: plan.sensors.seed,
            failed: o.failed,
            failure: o.failure.unwrap_or_default(),
            rmse: o.rmse,
            max_err: o.max_err,
            unit: o.unit,
            max_tilt_rad: o.max_tilt_rad,
            torque_sat_frac: sat.u2.max(sat.u3).max(sat.u4),
            rotor_sat_frac: o.rotor_sat_frac,
            solve_p50_us: o.solve_us.median,
            solve_p99_us: o.solve_us.p99,
            solve_max_us: o.solve_us.max,
            missed_ticks: flown.missed_ticks,
            wall_s: flown.wall_s,
        }
    }
}

/// One flown flight, in this process or through the process graph.
pub struct Flown<'a> {
    pub telemetry: &'a [TelemetryRow],
    pub controller: ControllerKind,
    /// Why it diverged, if it did.
    pub diagnosis: Option<String>,
    pub missed_ticks: u64,
    pub wall_s: f64,
}

impl<'a> Flown<'a> {
    /// A flight of this process. No tick is missed here; those whose
    /// attitude-controller compute exceeded the sample time are counted as
    /// the ticks a real-time loop would have missed.
    pub fn in_process(plan: &FlightPlan, result: &'a FlightResult) -> Self {
        let deadline_us = plan.ts_s() * 1e6;
        let rows = &result.telemetry;
        Self {
            telemetry: rows,
            controller: result.controller,
            diagnosis: result.divergence.as_ref().map(ToString::to_string),
            missed_ticks: rows
                .iter()
                .filter(|r| r.attitude_mpc_us > deadline_us)
                .count() as u64,
            wall_s: result.wall_s,
        }
    }
}

/// Flies `samples` on `jobs` workers, handing each finished sample and its
/// rows to `done` (from the worker that flew it, in no set order); an error
/// of `done` is the sweep's. Samples not yet started when `stop` is set are
/// left out; the first error ends the sweep once the samples in the air
/// have landed.
pub fn fly_samples(
    scenario: &Scenario,
    settings: &SweepSettings,
    seed: u64,
    samples: &[u32],
    jobs: usize,
    stop: &AtomicBool,
    done: impl Fn(&Sample, Vec<SweepRow>) -> Result<(), String> + Sync,
) -> Result<(), SweepError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| SweepError::Pool {
            jobs,
            message: e.to_string(),
        })?;
    pool.install(|| {
        samples.par_iter().with_max_len(1).try_for_each(|&i| {
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let flown = Sample::new(scenario, settings, seed, i).and_then(|sample| {
                let rows = sample.fly()?;
                done(&sample, rows).map_err(|message| SweepError::Record { sample: i, message })
            });
            if flown.is_err() {
                stop.store(true, Ordering::Relaxed);
            }
            flown
        })
    })
}
