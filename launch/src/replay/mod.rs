//! `quadmpc replay RUN FLIGHT`: a recorded flight played back.
//!
//! - `--service attitude-mpc|position-pid|estimator` (open loop,
//!   [`open_loop`]): the real service binary, alone in a namespace of its
//!   own, is fed the recorded inputs tick by tick; its answers are compared
//!   with the recorded ones. Same controller and build: identical, or the
//!   command fails (a regression check). `--controller` another MPC: a
//!   table of how its answers differ.
//! - `--verify` (closed loop, [`verify`]): the flight flown again from the
//!   run's resolved scenario, every message compared with the recording.

mod compare;
pub mod open_loop;
pub mod verify;

use crate::recording::Recording;
use anyhow::{Context, Result, bail};
use shared_types::outputs::{flight_of_telemetry_stem, flight_stem, recording_file};
use shared_types::scenario::FlightPlan;
use shared_types::{ControllerKind, ServiceKind};
use std::path::{Path, PathBuf};

/// What `quadmpc replay` was asked.
pub struct ReplayArgs<'a> {
    pub run: &'a Path,
    /// The flight's name, or the stem of its files.
    pub flight: &'a str,
    pub service: Option<ServiceKind>,
    pub controller: Option<ControllerKind>,
    /// Which MPC instance of the flight to replay (default: the first).
    pub id: Option<u32>,
    pub verify: bool,
    /// `--verify`: the run directory of the new flight.
    pub out: Option<&'a Path>,
}

/// `quadmpc replay`.
pub fn main(args: &ReplayArgs) -> Result<()> {
    let flight = Flight::find(args.run, args.flight)?;
    match (args.verify, args.service) {
        (true, None) => {
            if args.controller.is_some() || args.id.is_some() {
                bail!(
                    "--verify re-flies the flight as it was: --controller and --id are for --service"
                );
            }
            verify::main(&flight, args.out)
        }
        (false, Some(service)) => {
            if args.out.is_some() {
                bail!("--out is for --verify: an open-loop replay writes no run directory");
            }
            open_loop::main(&flight, service, args.controller, args.id)
        }
        (true, Some(_)) => {
            bail!("either --service (open loop) or --verify (closed loop), not both")
        }
        (false, None) => {
            bail!("say what to replay: --service attitude-mpc|position-pid|estimator, or --verify")
        }
    }
}

/// A recorded flight of a run directory.
pub struct Flight {
    pub run: PathBuf,
    pub name: String,
    pub recording: Recording,
    /// Its plan as the services read it (`plans/NNNN.json`).
    pub plan: FlightPlan,
    pub plan_file: PathBuf,
}

impl Flight {
    /// `flight` is a flight's name or the stem of its files.
    pub fn find(run: &Path, flight: &str) -> Result<Self> {
        let name = if run.join(recording_file(flight)).is_file() {
            flight.to_string()
        } else {
            flight_of_telemetry_stem(flight)
                .filter(|n| flight_stem(n) == flight && run.join(recording_file(n)).is_file())
                .ok_or_else(|| no_such_flight(run, flight))?
        };
        let recording = Recording::open(&run.join(recording_file(&name)))?;
        let (plan, plan_file) = plan_of(run, &name)?;
        Ok(Self {
            run: run.to_path_buf(),
            name,
            recording,
            plan,
            plan_file,
        })
    }
}

fn no_such_flight(run: &Path, flight: &str) -> anyhow::Error {
    let recorded: Vec<String> = std::fs::read_dir(run.join("recordings"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let stem = e.path().file_stem()?.to_string_lossy().to_string();
            flight_of_telemetry_stem(&stem)
        })
        .collect();
    if recorded.is_empty() {
        anyhow::anyhow!(
            "{} has no recordings (a run of `quadmpc run` with graph.record = \"mcap\" keeps them in recordings/)",
            run.display()
        )
    } else {
        anyhow::anyhow!(
            "{} has no recording of '{flight}'; it has: {}",
            run.display(),
            recorded.join(", ")
        )
    }
}

/// The plan file the launcher wrote for the flight `name`.
fn plan_of(run: &Path, name: &str) -> Result<(FlightPlan, PathBuf)> {
    let dir = run.join("plans");
    let entries =
        std::fs::read_dir(&dir).with_context(|| format!("cannot read {}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    files.sort();
    for path in files {
        let plan = quadmpc_services::load_plan(&path)?;
        if plan.name == name {
            return Ok((plan, path));
        }
    }
    bail!("{} holds no plan of '{name}'", dir.display())
}
