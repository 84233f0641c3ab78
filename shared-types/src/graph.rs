//! The process graph, declared once: which service reads and writes which
//! topic, what wakes it, and where it sits on a tick's critical path.
//!
//! The service shells open only the ports this table gives them, the
//! launcher derives a tick's critical path and the chain it watches from it,
//! reports and the dashboard list the services in its order, and
//! docs/architecture.md draws it (a test checks the drawing is this table's).
//!
//! Besides the data topics below, every service reads the launcher's
//! [`CONTROL`](crate::services::CONTROL) and writes its
//! [`STATUS`](crate::services::STATUS): the supervision plane, the same for
//! all.

use crate::ServiceKind;
use crate::outputs::TelemetryRow;
use crate::services::{
    ACTUATOR_COMMAND, ATTITUDE_COMMAND, ESTIMATE, HANDOVER, PARAMETERS, RECORDER_PROGRESS, SENSOR,
    SETPOINT, TICK, TRUE_STATE, Topic,
};

/// What makes a service compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// Its own clock: the launcher's go in lock-step, a timer in real time;
    /// in lock-step also the recorder's progress while the clock waits for it.
    Clock,
    /// Every sample of its one input.
    EachSample,
    /// The same tick's samples of its two inputs, whichever comes last
    /// (they come from independent services).
    PairEither,
    /// The same tick's samples of its two inputs, woken by the first only:
    /// the first is computed from the second's sample of the same tick, and
    /// a send delivers to every subscriber at once, so the second is here
    /// before the first could even be computed. Not waking on it saves a
    /// wake-up per tick (docs/performance.md, 'How the targets were met').
    PairFirst,
}

/// One service of the loop.
#[derive(Debug, Clone, Copy)]
pub struct Node {
    pub service: ServiceKind,
    /// What its step is, for the diagram.
    pub step: &'static str,
    /// Topics it subscribes to, in the order its step takes them.
    pub reads: &'static [Topic],
    /// Latest-value inputs: subscribed to, never woken by nor waited for.
    /// At tick k the step takes the last sample of tick ≤ k. Each comes from
    /// the writer of one of `reads`, whose shell sends it *before* that
    /// input of the same tick, and a send delivers to every subscriber at
    /// once: when the service has tick k's inputs, the context sample of
    /// tick k is already here, in lock-step and in real time alike, so the
    /// process graph and the in-process runner take the same one.
    pub context: &'static [Topic],
    /// Topics it publishes; the first is its answer on the critical path.
    pub writes: &'static [Topic],
    pub wake: Wake,
    /// Stage on a tick's critical path: stage n waits for stage n − 1, and
    /// the services of one stage compute at once.
    pub stage: u8,
    /// Its step's compute time in a telemetry row, µs.
    pub compute_us: fn(&TelemetryRow) -> f64,
}

/// The loop, in the order the services are listed (reference to vehicle
/// and back).
pub const LOOP: [Node; 5] = [
    Node {
        service: ServiceKind::Trajectory,
        step: "reference setpoint",
        reads: &[TICK],
        context: &[],
        writes: &[SETPOINT],
        wake: Wake::EachSample,
        stage: 1,
        compute_us: |r| r.trajectory_us,
    },
    Node {
        service: ServiceKind::PositionPid,
        step: "position loop",
        reads: &[SETPOINT, ESTIMATE],
        context: &[PARAMETERS],
        writes: &[ATTITUDE_COMMAND],
        wake: Wake::PairEither,
        stage: 2,
        compute_us: |r| r.position_pid_us,
    },
    Node {
        service: ServiceKind::AttitudeMpc,
        step: "attitude controller",
        reads: &[ATTITUDE_COMMAND, ESTIMATE],
        context: &[PARAMETERS],
        writes: &[ACTUATOR_COMMAND],
        wake: Wake::PairFirst,
        stage: 3,
        compute_us: |r| r.attitude_mpc_us,
    },
    Node {
        service: ServiceKind::Plant,
        step: "vehicle, sensors, clock, fallback",
        reads: &[
            ACTUATOR_COMMAND,
            ATTITUDE_COMMAND,
            HANDOVER,
            RECORDER_PROGRESS,
        ],
        context: &[],
        writes: &[TICK, SENSOR, TRUE_STATE],
        wake: Wake::Clock,
        stage: 0,
        compute_us: |r| r.plant_us,
    },
    Node {
        service: ServiceKind::Estimator,
        step: "state and parameter estimate",
        reads: &[SENSOR],
        context: &[],
        writes: &[ESTIMATE, PARAMETERS],
        wake: Wake::EachSample,
        stage: 1,
        compute_us: |r| r.estimator_us,
    },
];

/// Topics of the loop the launcher records: all of them, into the flight's
/// recording; all but tick and sensor also into its telemetry CSV.
pub const RECORDED: [Topic; 8] = [
    TRUE_STATE,
    TICK,
    SENSOR,
    SETPOINT,
    ATTITUDE_COMMAND,
    ESTIMATE,
    PARAMETERS,
    ACTUATOR_COMMAND,
];

/// The table's entry of `service`.
pub fn node(service: ServiceKind) -> &'static Node {
    LOOP.iter()
        .find(|n| n.service == service)
        .expect("every service is in the table")
}

/// The services a tick waits for after the plant has published it, by
/// stage, in table order within a stage: the chain a late tick is
/// explained by.
pub fn chain() -> impl Iterator<Item = &'static Node> {
    let last = LOOP.iter().map(|n| n.stage).max().unwrap_or(0);
    (1..=last).flat_map(|stage| LOOP.iter().filter(move |n| n.stage == stage))
}

/// Compute on a tick's critical path, µs: per stage the slowest service,
/// summed over the stages (the sensors are not included).
pub fn critical_path_us(row: &TelemetryRow) -> f64 {
    let last = LOOP.iter().map(|n| n.stage).max().unwrap_or(0);
    (0..=last)
        .map(|stage| {
            LOOP.iter()
                .filter(|n| n.stage == stage)
                .map(|n| (n.compute_us)(row))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::{ALL, MAX_MPC_INSTANCES, MAX_RESTARTS_AT_ONCE};

    /// Processes of the loop attached to `topic` on one side: the MPC
    /// counted once per instance alive at once.
    fn attached(topic: &Topic, side: fn(&Node) -> &'static [Topic]) -> usize {
        LOOP.iter()
            .filter(|n| side(n).contains(topic))
            .map(|n| match n.service {
                ServiceKind::AttitudeMpc => MAX_MPC_INSTANCES,
                _ => 1,
            })
            .sum()
    }

    /// What a service subscribes to: its inputs and its context.
    fn subscribed(n: &Node) -> impl Iterator<Item = &'static Topic> {
        n.reads.iter().chain(n.context)
    }

    #[test]
    fn every_topic_has_room_for_the_services_the_table_attaches() {
        for topic in ALL {
            let writers = attached(&topic, |n| n.writes);
            let readers = attached(&topic, |n| n.reads) + attached(&topic, |n| n.context);
            let restart = |n: usize| if n > 0 { n + MAX_RESTARTS_AT_ONCE } else { 0 };
            assert!(topic.max_publishers >= restart(writers), "{}", topic.name);
            assert!(topic.max_subscribers >= restart(readers), "{}", topic.name);
        }
    }

    #[test]
    fn every_data_topic_has_one_writer_and_a_reader_or_is_recorded() {
        for n in &LOOP {
            for topic in n.writes {
                let writers = LOOP.iter().filter(|w| w.writes.contains(topic)).count();
                assert_eq!(writers, 1, "{}", topic.name);
                let read = LOOP.iter().any(|r| subscribed(r).any(|t| t == topic));
                assert!(
                    read || RECORDED.contains(topic),
                    "{} goes nowhere",
                    topic.name
                );
            }
        }
    }

    #[test]
    fn each_service_is_in_the_table_once_and_pairs_read_two_topics() {
        for kind in ServiceKind::ALL {
            assert_eq!(LOOP.iter().filter(|n| n.service == kind).count(), 1);
        }
        for n in &LOOP {
            let inputs = match n.wake {
                Wake::EachSample => 1,
                Wake::PairEither | Wake::PairFirst => 2,
                Wake::Clock => n.reads.len(),
            };
            assert_eq!(n.reads.len(), inputs, "{}", n.service.name());
        }
    }

    #[test]
    fn a_context_input_comes_with_an_input_of_the_same_tick_and_wakes_nothing() {
        let mut seen = 0;
        for n in &LOOP {
            for topic in n.context {
                seen += 1;
                let name = n.service.name();
                assert!(!n.reads.contains(topic), "{name} waits for {}", topic.name);
                let writer = LOOP.iter().find(|w| w.writes.contains(topic)).unwrap();
                assert!(
                    n.reads.iter().any(|r| writer.writes.contains(r)),
                    "{name}: {} comes with none of its inputs",
                    topic.name
                );
            }
        }
        assert_eq!(seen, 2, "the position loop and the MPC read the parameters");
    }

    #[test]
    fn the_critical_path_is_the_plant_then_the_slower_of_trajectory_and_estimator_then_the_controllers()
     {
        let row = TelemetryRow {
            plant_us: 1.0,
            trajectory_us: 2.0,
            estimator_us: 30.0,
            position_pid_us: 400.0,
            attitude_mpc_us: 5000.0,
            ..TelemetryRow::default()
        };
        assert_eq!(critical_path_us(&row), 5431.0);
        let chain: Vec<_> = chain().map(|n| n.service.name()).collect();
        assert_eq!(
            chain,
            ["trajectory", "estimator", "position-pid", "attitude-mpc"]
        );
    }
}
