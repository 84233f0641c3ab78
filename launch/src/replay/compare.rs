//! What two runs of the same flight, or two runs of one service on the
//! same inputs, must agree on: every field of every message but the ones
//! that tell when and where it was computed — the sender's compute time and
//! pid (and a plant's wall time in its last status). Compared as protobuf
//! bytes, so every bit of every double counts (NaN payloads included).

use crate::recording::{Proto, Recorded, Recording};
use anyhow::Result;
use shared_types::outputs::EventRecord;
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControlMessage, Handover, ParameterEstimate, SensorReading,
    ServiceKind, ServiceState, ServiceStatus, Setpoint, StateEstimate, SwapReply, SwapRequest,
    Tick, TrueState,
};

/// A message with its timing zeroed: what must be identical.
pub trait Untimed: Recorded + Clone {
    /// A service's answer to a tick of the plant: whether the answer to the
    /// plant's last state comes before the launcher's Stop is a race.
    const ANSWER: bool = false;
    fn untimed(&self) -> Self;
    /// Order of messages of this channel that is the same in every run
    /// (several senders interleave at random): by tick, then sender.
    fn order(&self) -> (u64, u64) {
        (0, 0)
    }
}

macro_rules! stamped {
    ($answer:literal: $($ty:ty),*) => {$(
        impl Untimed for $ty {
            const ANSWER: bool = $answer;
            fn untimed(&self) -> Self {
                let mut m = *self;
                m.stamp.compute_ns = 0;
                m.stamp.pid = 0;
                m
            }
            fn order(&self) -> (u64, u64) {
                (self.stamp.tick, 0)
            }
        }
    )*};
}

stamped!(false: Tick, TrueState, SensorReading);
stamped!(true: Setpoint, AttitudeCommand, StateEstimate, ParameterEstimate);

impl Untimed for ActuatorCommand {
    const ANSWER: bool = true;
    fn untimed(&self) -> Self {
        let mut m = *self;
        m.stamp.compute_ns = 0;
        m.stamp.pid = 0;
        m
    }
    fn order(&self) -> (u64, u64) {
        (self.stamp.tick, u64::from(self.controller_id))
    }
}

impl Untimed for ServiceStatus {
    fn untimed(&self) -> Self {
        let mut m = *self;
        m.pid = 0;
        let last = [ServiceState::Done as u32, ServiceState::Diverged as u32].contains(&m.state);
        // A plant's last report carries its wall time.
        if last {
            m.detail = 0;
        }
        // A service reports the last tick it answered: whether it answered
        // the plant's last state before the Stop is a race, and an MPC
        // retired by a handover answers until the launcher has stopped it.
        if last && m.service != ServiceKind::Plant as u32 {
            m.tick = 0;
        }
        m
    }
    /// Services report at their own pace: compared as a set.
    fn order(&self) -> (u64, u64) {
        (
            (u64::from(self.service) << 32) | u64::from(self.controller_id),
            (u64::from(self.state) << 48) | self.tick,
        )
    }
}

macro_rules! as_is {
    ($($ty:ty),*) => {$(
        impl Untimed for $ty {
            fn untimed(&self) -> Self {
                *self
            }
        }
    )*};
}

as_is!(ControlMessage, Handover, SwapRequest, SwapReply);

impl Untimed for EventRecord {
    /// The wall-clock parts of an event: how long its handover took, and
    /// the detail (pids, milliseconds).
    fn untimed(&self) -> Self {
        EventRecord {
            handover_ms: None,
            detail: String::new(),
            ..self.clone()
        }
    }
}

/// One message where two sequences differ.
#[derive(Debug)]
pub struct Difference {
    /// Position in the channel, in [`Untimed::order`].
    pub index: usize,
    pub expected: Option<String>,
    pub got: Option<String>,
}

/// The messages of `M`'s channel in a stable order, untimed; of a flight of
/// `ticks` ticks, the answers to ticks before the last ([`Untimed::ANSWER`]).
pub fn channel<M: Untimed + std::fmt::Debug>(r: &Recording, ticks: u64) -> Result<Vec<M>> {
    let mut all: Vec<M> = r
        .all::<M>()?
        .iter()
        .filter(|m| !M::ANSWER || m.order().0 < ticks)
        .map(Untimed::untimed)
        .collect();
    all.sort_by_key(Untimed::order);
    Ok(all)
}

/// The MPCs' answers up to the last tick each instance flew: after that an
/// instance retired by a handover answers in the shadow until the launcher
/// has stopped it, for as many ticks as the wall clock gives it. Returns
/// them untimed and in order, and how many were left out.
pub fn flown_answers(r: &Recording) -> Result<(Vec<ActuatorCommand>, usize)> {
    // The state after tick k names the instance that flew over tick k.
    let mut last_flown = std::collections::BTreeMap::new();
    for s in r.all::<TrueState>()? {
        if let Some(k) = s.stamp.tick.checked_sub(1) {
            let last = last_flown.entry(s.active_controller).or_insert(k);
            *last = (*last).max(k);
        }
    }
    let all = channel::<ActuatorCommand>(r, u64::MAX)?;
    let total = all.len();
    let kept: Vec<ActuatorCommand> = all
        .into_iter()
        .filter(|a| {
            last_flown
                .get(&a.controller_id)
                .is_some_and(|&k| a.stamp.tick <= k)
        })
        .collect();
    let left_out = total - kept.len();
    Ok((kept, left_out))
}

/// Where `got` first differs from `expected`, and how many differ.
pub fn differences<M: Untimed + std::fmt::Debug>(
    expected: &[M],
    got: &[M],
) -> (usize, Option<Difference>) {
    let mut count = 0;
    let mut first = None;
    for i in 0..expected.len().max(got.len()) {
        let (e, g) = (expected.get(i), got.get(i));
        if e.map(Proto::encode) != g.map(Proto::encode) {
            count += 1;
            first.get_or_insert_with(|| Difference {
                index: i,
                expected: e.map(|m| format!("{m:?}")),
                got: g.map(|m| format!("{m:?}")),
            });
        }
    }
    (count, first)
}
