//! Names and settings of every iceoryx2 service of the graph, defined once.
//!
//! iceoryx2 fixes a service's settings when the first process creates it, and
//! refuses a later opener that asks for more, so every process must open each
//! service with exactly these numbers. Each topic is a publish/subscribe
//! service paired with an event service of the same name: publish/subscribe
//! has no wake-up of its own.

/// Settings of one topic (publish/subscribe + its event service).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    pub name: &'static str,
    pub max_publishers: usize,
    pub max_subscribers: usize,
    /// Largest buffer any subscriber may ask for.
    pub max_buffer: usize,
    /// Samples a late subscriber receives on connecting.
    pub history: usize,
}

/// Buffer a subscriber inside the loop asks for: lock-step keeps at most a
/// couple of samples in flight, real-time mode a few more.
pub const LOOP_BUFFER: usize = 16;
/// Buffer of recording subscribers (launcher, server): they may fall behind
/// the loop for a while without losing telemetry.
pub const RECORDER_BUFFER: usize = 8192;
/// Ticks a lock-step plant may run ahead of what the launcher's recorder
/// has drained ([`RECORDER_PROGRESS`]) before it holds its clock. Half the
/// recorder's buffer: during a swap two MPC instances publish on one topic,
/// two samples a tick, and the window's worth must still fit unread.
pub const RECORDER_WINDOW: u64 = RECORDER_BUFFER as u64 / 2;
/// Processes of the loop, one per service: trajectory, position loop,
/// attitude MPC, plant, estimator.
pub const LOOP_SERVICES: usize = 5;
/// MPC processes alive at once: the flying one and, during a swap, the new
/// one in shadow mode. The launcher queues swap requests, so a burst of them
/// never starts a third.
pub const MAX_MPC_INSTANCES: usize = 2;
/// Replacements started while a crashed process's ports are still
/// registered (its dead node not yet cleaned up): the launcher restarts one
/// service at a time.
pub const MAX_RESTARTS_AT_ONCE: usize = 1;
/// `quadmpc serve` processes that may follow one flight. Each holds one
/// subscriber per topic it reads and one swap-request publisher, and fans
/// them out to any number of browsers; one more refuses to attach (it counts
/// the readers' nodes first), so a viewer never takes a port of the loop.
pub const MAX_READERS: usize = 4;
/// Upper bound of nodes on one service: the loop's services with a second
/// MPC and a replacement, the launcher, and the readers.
pub const MAX_NODES: usize =
    LOOP_SERVICES + (MAX_MPC_INSTANCES - 1) + MAX_RESTARTS_AT_ONCE + 1 + MAX_READERS;

/// Who attaches to one side of a topic: loop processes (an MPC counted
/// [`MAX_MPC_INSTANCES`] times), ports of the launcher (recorder,
/// supervision), and ports of each `quadmpc serve` process.
#[derive(Clone, Copy)]
struct Side {
    services: usize,
    launcher: usize,
    reader: usize,
}

const fn side(services: usize, launcher: usize, reader: usize) -> Side {
    Side {
        services,
        launcher,
        reader,
    }
}

/// Ports of one side: its loop processes and a replacement for one of them
/// (the dead one's ports still counted), the launcher's, every reader's.
const fn ports(s: Side) -> usize {
    let restart = if s.services > 0 {
        MAX_RESTARTS_AT_ONCE
    } else {
        0
    };
    s.services + restart + s.launcher + s.reader * MAX_READERS
}

const fn topic(name: &'static str, publishers: Side, subscribers: Side, history: usize) -> Topic {
    Topic {
        name,
        max_publishers: ports(publishers),
        max_subscribers: ports(subscribers),
        max_buffer: RECORDER_BUFFER,
        history,
    }
}

const MPC: usize = MAX_MPC_INSTANCES;

/// Plant → trajectory, and the server (it wakes on ticks); recorded.
pub const TICK: Topic = topic("quadmpc/tick", side(1, 0, 0), side(1, 1, 1), 0);
/// Trajectory → position loop; recorded.
pub const SETPOINT: Topic = topic("quadmpc/setpoint", side(1, 0, 0), side(1, 1, 1), 0);
/// Plant → estimator; recorded.
pub const SENSOR: Topic = topic("quadmpc/sensor", side(1, 0, 0), side(1, 1, 0), 0);
/// Estimator → position loop and the MPCs; recorded.
pub const ESTIMATE: Topic = topic("quadmpc/estimate", side(1, 0, 0), side(1 + MPC, 1, 1), 0);
/// Estimator → position loop and the MPCs (read as context: the latest
/// sample, never a wake-up); recorded. History 1: an MPC started for a swap
/// or a restart sees the current estimate at once, not the nominal values.
pub const PARAMETERS: Topic = topic("quadmpc/parameters", side(1, 0, 0), side(1 + MPC, 1, 1), 1);
/// Position loop → the MPCs and the plant (its fallback); recorded.
pub const ATTITUDE_COMMAND: Topic = topic(
    "quadmpc/attitude-command",
    side(1, 0, 0),
    side(MPC + 1, 1, 1),
    0,
);
/// Every MPC alive publishes here (a swap, a restart) → the plant; recorded.
pub const ACTUATOR_COMMAND: Topic = topic(
    "quadmpc/actuator-command",
    side(MPC, 0, 0),
    side(1, 1, 1),
    0,
);
/// Plant → recorded only.
pub const TRUE_STATE: Topic = topic("quadmpc/true-state", side(1, 0, 0), side(0, 1, 1), 0);
/// Every service → the launcher.
pub const STATUS: Topic = topic(
    "quadmpc/status",
    side(LOOP_SERVICES - 1 + MPC, 0, 0),
    side(0, 1, 0),
    0,
);
/// Launcher → every service. History 1: a process that connects late still
/// sees the last command.
pub const CONTROL: Topic = topic(
    "quadmpc/control",
    side(0, 1, 0),
    side(LOOP_SERVICES - 1 + MPC, 0, 0),
    1,
);
/// Launcher → plant.
pub const HANDOVER: Topic = topic("quadmpc/handover", side(0, 1, 0), side(1, 0, 0), 1);
/// Launcher → plant: the newest tick its recorder has drained completely,
/// sent after a drain that got further. History 1: a plant that opens late
/// (a restart) still sees where the recorder stands.
pub const RECORDER_PROGRESS: Topic =
    topic("quadmpc/recorder-progress", side(0, 1, 0), side(1, 0, 0), 1);
/// Live swap requests to the launcher (publisher: `quadmpc serve`). No
/// history: a request is for now, not for a launcher that connects later.
pub const SWAP_REQUEST: Topic = topic("quadmpc/swap-request", side(0, 0, 1), side(0, 1, 0), 0);
/// The launcher's answers to swap requests (publisher: the launcher).
pub const SWAP_REPLY: Topic = topic("quadmpc/swap-reply", side(0, 1, 0), side(0, 0, 1), 0);

pub const ALL: [Topic; 14] = [
    TICK,
    SETPOINT,
    SENSOR,
    ESTIMATE,
    PARAMETERS,
    ATTITUDE_COMMAND,
    ACTUATOR_COMMAND,
    TRUE_STATE,
    STATUS,
    CONTROL,
    HANDOVER,
    RECORDER_PROGRESS,
    SWAP_REQUEST,
    SWAP_REPLY,
];

/// iceoryx2 prefix of a run's namespace: processes of different runs (and
/// parallel tests) never see each other's services.
pub fn namespace_prefix(run_id: &str) -> String {
    let clean: String = run_id
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    format!("qmpc_{clean}_")
}
