//! A flight's recording (`recordings/<flight>.mcap`) through the real
//! `quadmpc run`: every message as the telemetry CSV and metrics.json have
//! it, one per tick on each loop channel, read by quadmpc and by readers
//! written elsewhere (PyPI's `mcap`, Rerun's CLI).

use quadmpc::recorder::TickMessages;
use quadmpc::recording::{Recorded, Recording};
use quadmpc_tests::{Finished, Run};
use shared_types::outputs::{EventRecord, RecordingSummary, TelemetryRow, recording_file};
use shared_types::scenario::{FlightPlan, Scenario};
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControllerKind, ParameterEstimate, SensorReading, Setpoint,
    StateEstimate, Tick, TrueState,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// Generous wall-clock bound of a test run (the machine is shared).
const LIMIT: Duration = Duration::from_secs(600);

/// LMPC on a circle, swapped to NMPC at 8 s, the NMPC killed at 14 s:
/// every launcher-side message a scenario flight has.
const SWAP_AND_KILL: &str = include_str!("../../scenarios/swap-and-kill.toml");

fn plan(scenario: &str) -> FlightPlan {
    Scenario::parse(scenario).unwrap().flights().remove(0)
}

/// Flies the scenario; its one flight's plan and what the run left.
fn fly(scenario: &str) -> (FlightPlan, Finished) {
    let done = Run::start(scenario).wait(LIMIT);
    done.expect_success();
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());
    (plan(scenario), done)
}

fn recording_path(done: &Finished, plan: &FlightPlan) -> PathBuf {
    done.run.run_dir().join(recording_file(&plan.name))
}

/// Ticks of a loop channel's messages, checked: the plant's channels have
/// one per tick 0..=ticks; an answer to the state after the last interval
/// races with the launcher's Stop (the services may not have sent it yet),
/// so the services' channels have one per tick 0..ticks and at most one
/// for tick `ticks`.
fn one_per_tick<M: Recorded>(messages: &[M], tick: impl Fn(&M) -> u64, ticks: u64, plant: bool) {
    let seen: Vec<u64> = messages.iter().map(tick).collect();
    let whole: Vec<u64> = (0..ticks).collect();
    let with_last: Vec<u64> = (0..=ticks).collect();
    if plant {
        assert!(seen == with_last, "{}: {} messages", M::TOPIC, seen.len());
    } else {
        assert!(
            seen == whole || seen == with_last,
            "{}: {} messages, not one per tick",
            M::TOPIC,
            seen.len()
        );
    }
}

/// The CSV line of a row, as the launcher writes it (shortest round-trip
/// numbers: equal lines are equal bits).
fn csv_line(row: &TelemetryRow) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.serialize(row).unwrap();
    String::from_utf8(w.into_inner().unwrap())
        .unwrap()
        .trim_end()
        .to_string()
}

#[test]
fn a_flight_is_recorded_message_for_message_as_its_telemetry_has_it() {
    let (plan, done) = fly(SWAP_AND_KILL);
    let path = recording_path(&done, &plan);
    let rec = Recording::open(&path).unwrap();
    rec.require_complete().unwrap();
    let ticks = plan.ticks();
    assert_eq!(rec.flight("flight"), Some(plan.name.as_str()));
    assert_eq!(rec.flight("ticks"), Some(ticks.to_string().as_str()));
    assert_eq!(rec.flight("mode"), Some("lock-step"));

    let truth: Vec<TrueState> = rec.all().unwrap();
    let tick_messages: Vec<Tick> = rec.all().unwrap();
    let sensor: Vec<SensorReading> = rec.all().unwrap();
    let setpoint: Vec<Setpoint> = rec.all().unwrap();
    let attitude: Vec<AttitudeCommand> = rec.all().unwrap();
    let estimate: Vec<StateEstimate> = rec.all().unwrap();
    let parameters: Vec<ParameterEstimate> = rec.all().unwrap();
    let actuators: Vec<ActuatorCommand> = rec.all().unwrap();
    one_per_tick(&truth, |m| m.stamp.tick, ticks, true);
    one_per_tick(&tick_messages, |m| m.stamp.tick, ticks, true);
    one_per_tick(&sensor, |m| m.stamp.tick, ticks, true);
    one_per_tick(&setpoint, |m| m.stamp.tick, ticks, false);
    one_per_tick(&attitude, |m| m.stamp.tick, ticks, false);
    one_per_tick(&estimate, |m| m.stamp.tick, ticks, false);
    one_per_tick(&parameters, |m| m.stamp.tick, ticks, false);
    assert_eq!(
        tick_messages.last().unwrap().last,
        1,
        "the last tick says so"
    );
    // The swap's new MPC shadows the old one: more answers than ticks.
    assert!(actuators.len() as u64 > ticks, "{}", actuators.len());

    // Every column of every row, from the recorded messages alone. Row k:
    // the state at tick k, the command applied after it (with tick k + 1).
    let csv_path = done
        .run
        .run_dir()
        .join(shared_types::outputs::telemetry_file(&plan.name));
    let text = std::fs::read_to_string(&csv_path).unwrap();
    let lines: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(lines.len() as u64, ticks);
    for (k, line) in lines.iter().enumerate() {
        let (now, after) = (&truth[k], &truth[k + 1]);
        let flew = after.active_controller;
        let answer = actuators
            .iter()
            .find(|a| a.stamp.tick == k as u64 && a.controller_id == flew && flew != 0);
        let controller = answer
            .and_then(|a| ControllerKind::from_u32(a.controller_kind))
            .unwrap_or(ControllerKind::FallbackPd);
        let expected = TickMessages {
            truth: now,
            after,
            setpoint: &setpoint[k],
            attitude: &attitude[k],
            estimate: &estimate[k],
            parameters: &parameters[k],
            answer,
        }
        .row(controller);
        assert_eq!(csv_line(&expected), *line, "row {k}");
        // The sensor carries the applied command too.
        assert_eq!(
            sensor[k + 1].applied.map(f64::to_bits),
            after.applied.map(f64::to_bits),
            "tick {}",
            k + 1
        );
    }
    // The swap and the kill flew: three MPC instances, the fallback between.
    let flown: std::collections::BTreeSet<u32> =
        truth.iter().map(|t| t.active_controller).collect();
    assert_eq!(flown, [0, 1, 2, 3].into());

    let m = done.metrics();
    let events: Vec<EventRecord> = rec.all().unwrap();
    let expected: Vec<EventRecord> = m
        .events
        .iter()
        .filter(|e| e.flight == plan.name)
        .cloned()
        .collect();
    assert_eq!(events, expected);
    let kinds: Vec<&str> = events.iter().map(|e| e.kind.as_str()).collect();
    assert!(
        kinds.contains(&"swap") && kinds.contains(&"kill"),
        "{kinds:?}"
    );
    assert_eq!(
        m.services[0].recording,
        Some(RecordingSummary {
            messages: rec.messages.len() as u64,
            bytes: std::fs::metadata(&path).unwrap().len(),
            lost_messages: 0,
        })
    );
}

#[test]
fn record_none_writes_no_recording() {
    let scenario = SWAP_AND_KILL.replace("[graph]", "[graph]\nrecord = \"none\"");
    let (plan, done) = fly(&scenario);
    assert!(!done.run.run_dir().join("recordings").exists());
    assert!(!recording_path(&done, &plan).exists());
    assert_eq!(done.metrics().services[0].recording, None);
    // The flight itself is the same: its telemetry is all there.
    assert_eq!(done.telemetry(&plan.name).len() as u64, plan.ticks());
}

/// Whether an outside reader can run here; when it cannot, the test says
/// why and passes, unless `require` (an environment variable) is 1.
fn available(require: &str, probe: &mut Command) -> bool {
    let why = match probe.output() {
        Ok(out) if out.status.success() => return true,
        Ok(out) => {
            String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr)
        }
        Err(e) => e.to_string(),
    };
    let probe = format!("{probe:?}");
    assert!(
        std::env::var(require).as_deref() != Ok("1"),
        "{require}=1 but {probe} failed: {why}"
    );
    eprintln!("skipped: {probe} failed ({why}); set {require}=1 to make this a failure");
    false
}

fn run(command: &mut Command) -> String {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{command:?}: {e}"));
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{command:?} failed ({}):\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

fn repo_file(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

#[test]
fn a_python_mcap_reader_agrees_with_the_telemetry() {
    let probe = "import mcap, mcap_protobuf.decoder, google.protobuf";
    if !available(
        "QUADMPC_REQUIRE_PYTHON",
        Command::new("python3").args(["-c", probe]),
    ) {
        return;
    }
    let (_, done) = fly(SWAP_AND_KILL);
    let said = run(Command::new("python3")
        .arg(repo_file("tests/external/read_recording.py"))
        .arg(done.run.run_dir()));
    assert!(said.contains("agree"), "{said}");
}

/// The value after `key: ` in a struct of Rerun's printout.
fn printed<'a>(row: &'a str, key: &str) -> &'a str {
    let rest = row
        .split_once(&format!(" {key}: "))
        .unwrap_or_else(|| panic!("no {key} in {row}"))
        .1;
    rest.split([',', '}', '…']).next().unwrap()
}

#[test]
fn rerun_converts_a_recording_and_decodes_its_messages() {
    if !available(
        "QUADMPC_REQUIRE_RERUN",
        Command::new("rerun").arg("--version"),
    ) {
        return;
    }
    let (plan, done) = fly(SWAP_AND_KILL);
    let mcap = recording_path(&done, &plan);
    let dir = done.run.dir.path();
    let convert = |rrd: &Path, topics: &str| {
        run(Command::new("rerun")
            .args(["mcap", "convert"])
            .arg(&mcap)
            .args(["-y", topics, "-o"])
            .arg(rrd));
    };
    let whole = dir.join("whole.rrd");
    convert(&whole, ".*");
    // Its chunks of decoded true states hold one row per tick.
    let summary = run(Command::new("rerun").args(["rrd", "print"]).arg(&whole));
    let rows: u64 = summary
        .lines()
        .filter(|l| {
            l.ends_with("- /quadmpc/true-state - data columns: [quadmpc.TrueState:message]")
        })
        .map(|l| {
            let n = l.split(" with ").nth(1).and_then(|r| r.split(' ').next());
            n.and_then(|n| n.parse::<u64>().ok())
                .unwrap_or_else(|| panic!("{l}"))
        })
        .sum();
    assert_eq!(rows, plan.ticks() + 1, "{summary}");
    // The events, decoded from our schema, are those of metrics.json.
    let events = dir.join("events.rrd");
    convert(&events, "^quadmpc/events$");
    let table = run(Command::new("rerun")
        .args(["rrd", "print", "-vvv"])
        .arg(&events));
    let expected: Vec<(String, f64)> = done
        .metrics()
        .events
        .iter()
        .map(|e| (e.kind.clone(), e.at_s))
        .collect();
    // A row per message; its struct starts with the flight.
    let decoded: Vec<(String, f64)> = table
        .lines()
        .filter(|l| l.contains("[{flight: "))
        .map(|row| {
            let at_s = printed(row, "at_s");
            let parsed = at_s.parse().unwrap_or_else(|_| panic!("{at_s} in {row}"));
            (printed(row, "kind").to_string(), parsed)
        })
        .collect();
    assert_eq!(decoded, expected, "{table}");
}
