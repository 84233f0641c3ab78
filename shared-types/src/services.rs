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
/// Upper bound of nodes on one service: five services, a shadow MPC, a
/// restarted process, the launcher and the server.
pub const MAX_NODES: usize = 16;

const fn topic(name: &'static str, max_publishers: usize, history: usize) -> Topic {
    Topic {
        name,
        max_publishers,
        max_subscribers: 8,
        max_buffer: RECORDER_BUFFER,
        history,
    }
}

pub const TICK: Topic = topic("quadmpc/tick", 2, 0);
pub const SETPOINT: Topic = topic("quadmpc/setpoint", 2, 0);
pub const SENSOR: Topic = topic("quadmpc/sensor", 2, 0);
pub const ESTIMATE: Topic = topic("quadmpc/estimate", 2, 0);
pub const ATTITUDE_COMMAND: Topic = topic("quadmpc/attitude-command", 2, 0);
/// Several MPC processes publish here during a swap or a restart.
pub const ACTUATOR_COMMAND: Topic = topic("quadmpc/actuator-command", 6, 0);
pub const TRUE_STATE: Topic = topic("quadmpc/true-state", 2, 0);
pub const STATUS: Topic = topic("quadmpc/status", 12, 0);
/// History 1: a process that connects late still sees the last command.
pub const CONTROL: Topic = topic("quadmpc/control", 2, 1);
pub const HANDOVER: Topic = topic("quadmpc/handover", 2, 1);
/// Live swap requests to the launcher (publisher: `quadmpc serve`). No
/// history: a request is for now, not for a launcher that connects later.
pub const SWAP_REQUEST: Topic = topic("quadmpc/swap-request", 2, 0);

pub const ALL: [Topic; 11] = [
    TICK,
    SETPOINT,
    SENSOR,
    ESTIMATE,
    ATTITUDE_COMMAND,
    ACTUATOR_COMMAND,
    TRUE_STATE,
    STATUS,
    CONTROL,
    HANDOVER,
    SWAP_REQUEST,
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
