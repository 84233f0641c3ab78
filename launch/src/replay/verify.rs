//! Closed-loop replay: the flight flown again from the run's resolved
//! scenario (`RUN/scenario.toml`, what `quadmpc run RUN/scenario.toml`
//! flies), through the whole graph, and every message of the new
//! recording set against the old one. Lock-step flights are deterministic
//! to the bit — the scenario's swaps, kills and freezes are applied while
//! the plant's clock is held, so they fall on the same ticks — so anything
//! but the timing fields must be identical.

use super::Flight;
use super::compare::{self, Difference, Untimed};
use crate::graph::Binaries;
use crate::recording::{Recorded, Recording, writer};
use anyhow::{Context, Result, bail};
use shared_types::outputs::{EventRecord, flight_stem, recording_file};
use shared_types::scenario::LoopMode;
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControlMessage, Handover, ParameterEstimate, SensorReading,
    ServiceStatus, Setpoint, StateEstimate, SwapReply, SwapRequest, SwapVerdict, Tick, TrueState,
};
use std::path::{Path, PathBuf};

pub fn main(flight: &Flight, out: Option<&Path>) -> Result<()> {
    if flight.plan.graph.mode != LoopMode::LockStep {
        bail!(
            "'{}' flew in {} mode: which answers came late depended on the machine, so it cannot be flown again message for message (only lock-step flights can be verified)",
            flight.name,
            flight.plan.graph.mode.name()
        );
    }
    let accepted_live_swaps = flight
        .recording
        .all::<SwapReply>()?
        .iter()
        .filter(|r| r.verdict == SwapVerdict::Accepted as u32)
        .count();
    if accepted_live_swaps > 0 {
        bail!(
            "'{}' was swapped live ({}): a re-flight follows the scenario's events only",
            flight.name,
            crate::count(accepted_live_swaps, "accepted request")
        );
    }
    flight.recording.require_complete()?;
    let scenario_file = flight.run.join("scenario.toml");
    let (scenario, src) = crate::scenario_file::load_with(Some(&scenario_file), &[])?;
    let plan = scenario
        .flights()
        .into_iter()
        .find(|p| p.name == flight.name)
        .with_context(|| {
            format!(
                "{} has no flight '{}'",
                scenario_file.display(),
                flight.name
            )
        })?;
    if serde_json::to_value(&plan)? != serde_json::to_value(&flight.plan)? {
        bail!(
            "{} no longer gives the plan '{}' flew ({}): was it edited?",
            scenario_file.display(),
            flight.name,
            flight.plan_file.display()
        );
    }
    let dir = match out {
        Some(d) => d.to_path_buf(),
        None => fresh_dir(&flight.run.join("replays").join(flight_stem(&flight.name))),
    };
    crate::say!("re-flying '{}' into {}", flight.name, dir.display());
    crate::run::fly_into(&scenario, vec![plan], &src, &dir, &Binaries::locate()?)?;
    let again = Recording::open(&dir.join(recording_file(&flight.name)))?;
    again.require_complete()?;
    let channels = compare_all(&flight.recording, &again, flight.plan.ticks())?;
    let mut differing = Vec::new();
    for c in &channels {
        match &c.first {
            None => crate::say!("  {:<26} {:>7}  identical", c.topic, c.messages),
            Some(d) => {
                crate::say!("  {:<26} {:>7}  {} differ", c.topic, c.messages, c.count);
                differing.push(format!(
                    "{}: message {}:\n    recorded: {}\n    again:    {}",
                    c.topic,
                    d.index,
                    d.expected.as_deref().unwrap_or("nothing"),
                    d.got.as_deref().unwrap_or("nothing")
                ));
            }
        }
    }
    if !differing.is_empty() {
        bail!(
            "the re-flight differs from the recording on {}; the first difference of each:\n  {}",
            crate::count(differing.len(), "channel"),
            differing.join("\n  ")
        );
    }
    let total: usize = channels.iter().map(|c| c.messages).sum();
    crate::say!(
        "verified: {} on {} identical to the recording (every field but compute times, pids and wall times)",
        crate::count(total, "message"),
        crate::count(channels.len(), "channel")
    );
    Ok(())
}

/// `base`, else `base-2`, `base-3`…: the first that does not exist.
fn fresh_dir(base: &Path) -> PathBuf {
    let mut dir = base.to_path_buf();
    let mut n = 1;
    while dir.exists() {
        n += 1;
        dir = PathBuf::from(format!("{}-{n}", base.display()));
    }
    dir
}

/// One channel of two recordings set side by side.
pub struct ChannelComparison {
    pub topic: &'static str,
    /// In the recording.
    pub messages: usize,
    /// Messages that differ.
    pub count: usize,
    pub first: Option<Difference>,
}

fn side_by_side<M: Untimed + Recorded + std::fmt::Debug>(
    a: &Recording,
    b: &Recording,
    ticks: u64,
) -> Result<ChannelComparison> {
    let (expected, got) = (
        compare::channel::<M>(a, ticks)?,
        compare::channel::<M>(b, ticks)?,
    );
    let (count, first) = compare::differences(&expected, &got);
    Ok(ChannelComparison {
        topic: M::TOPIC,
        messages: expected.len(),
        count,
        first,
    })
}

/// The MPCs' answers while they flew ([`compare::flown_answers`]).
fn flown_side_by_side(a: &Recording, b: &Recording) -> Result<ChannelComparison> {
    let ((expected, left_out), (got, _)) = (compare::flown_answers(a)?, compare::flown_answers(b)?);
    if left_out > 0 {
        crate::say!(
            "  ({} of retired MPCs after their last flown tick not compared: the wall clock decides how many there are)",
            crate::count(left_out, "answer")
        );
    }
    let (count, first) = compare::differences(&expected, &got);
    Ok(ChannelComparison {
        topic: ActuatorCommand::TOPIC,
        messages: expected.len(),
        count,
        first,
    })
}

/// A Foxglove channel, made from the loop's messages: as written.
fn raw_side_by_side(topic: &'static str, a: &Recording, b: &Recording) -> ChannelComparison {
    let of = |r: &Recording| -> Vec<(u64, Vec<u8>)> {
        r.messages
            .iter()
            .filter(|m| m.topic == topic)
            .map(|m| (m.log_time_ns, m.data.clone()))
            .collect()
    };
    let (expected, got) = (of(a), of(b));
    let count = (0..expected.len().max(got.len()))
        .filter(|&i| expected.get(i) != got.get(i))
        .count();
    let first = (0..expected.len().max(got.len()))
        .find(|&i| expected.get(i) != got.get(i))
        .map(|index| Difference {
            index,
            expected: expected
                .get(index)
                .map(|m| format!("{} bytes at {} ns", m.1.len(), m.0)),
            got: got
                .get(index)
                .map(|m| format!("{} bytes at {} ns", m.1.len(), m.0)),
        });
    ChannelComparison {
        topic,
        messages: expected.len(),
        count,
        first,
    }
}

/// Every channel of `a` set against `b`, recordings of a flight of `ticks` ticks.
pub fn compare_all(a: &Recording, b: &Recording, ticks: u64) -> Result<Vec<ChannelComparison>> {
    Ok(vec![
        side_by_side::<Tick>(a, b, ticks)?,
        side_by_side::<Setpoint>(a, b, ticks)?,
        side_by_side::<AttitudeCommand>(a, b, ticks)?,
        flown_side_by_side(a, b)?,
        side_by_side::<TrueState>(a, b, ticks)?,
        side_by_side::<SensorReading>(a, b, ticks)?,
        side_by_side::<StateEstimate>(a, b, ticks)?,
        side_by_side::<ParameterEstimate>(a, b, ticks)?,
        side_by_side::<ServiceStatus>(a, b, ticks)?,
        side_by_side::<ControlMessage>(a, b, ticks)?,
        side_by_side::<Handover>(a, b, ticks)?,
        side_by_side::<SwapRequest>(a, b, ticks)?,
        side_by_side::<SwapReply>(a, b, ticks)?,
        side_by_side::<EventRecord>(a, b, ticks)?,
        raw_side_by_side(writer::POSE, a, b),
        raw_side_by_side(writer::REFERENCE_PATH, a, b),
        raw_side_by_side(writer::FLOWN_PATH, a, b),
    ])
}
