//! What every service checks before it uses a message: finite numbers, tick
//! order, controller id. A message that fails is counted, reported and
//! dropped — never applied.

use shared_types::{
    ActuatorCommand, AttitudeCommand, Finite, ParameterEstimate, SensorReading, Setpoint,
    StateEstimate, Tick, TrueState,
};

/// Messages that answer a control tick.
pub trait Ticked {
    fn tick(&self) -> u64;
}

macro_rules! ticked {
    ($($t:ty),*) => {$(impl Ticked for $t { fn tick(&self) -> u64 { self.stamp.tick } })*};
}
ticked!(
    Tick,
    Setpoint,
    AttitudeCommand,
    ActuatorCommand,
    SensorReading,
    StateEstimate,
    ParameterEstimate,
    TrueState
);

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    #[error("{topic} tick {tick}: field `{field}` is not finite")]
    NonFinite {
        topic: &'static str,
        tick: u64,
        field: &'static str,
    },
    #[error("{topic}: tick {tick} does not follow tick {last}")]
    OutOfOrder {
        topic: &'static str,
        tick: u64,
        last: u64,
    },
    #[error("{topic}: tick {tick} is ahead of the plant's tick {current}")]
    FromTheFuture {
        topic: &'static str,
        tick: u64,
        current: u64,
    },
    #[error("actuator command tick {tick}: controller id 0 is reserved for the plant's fallback")]
    ReservedControllerId { tick: u64 },
    #[error("handover to controller id 0: hand over to an MPC instance")]
    HandoverToFallback,
}

impl Rejection {
    pub fn tick(&self) -> u64 {
        match self {
            Self::NonFinite { tick, .. }
            | Self::OutOfOrder { tick, .. }
            | Self::FromTheFuture { tick, .. }
            | Self::ReservedControllerId { tick } => *tick,
            Self::HandoverToFallback => 0,
        }
    }
}

/// Checks one input stream: every message finite, ticks strictly increasing.
#[derive(Debug)]
pub struct InputCheck {
    topic: &'static str,
    last: Option<u64>,
}

impl InputCheck {
    pub fn new(topic: &'static str) -> Self {
        Self { topic, last: None }
    }

    pub fn check<T: Finite + Ticked>(&mut self, message: &T) -> Result<(), Rejection> {
        let tick = message.tick();
        if let Some(field) = message.first_non_finite() {
            return Err(Rejection::NonFinite {
                topic: self.topic,
                tick,
                field,
            });
        }
        if let Some(last) = self.last
            && tick <= last
        {
            return Err(Rejection::OutOfOrder {
                topic: self.topic,
                tick,
                last,
            });
        }
        self.last = Some(tick);
        Ok(())
    }
}

/// Pairs two inputs that answer the same tick (e.g. setpoint and estimate).
/// Only the newest of each is kept: an older one can never be matched once
/// the other side has moved on.
#[derive(Debug)]
pub struct Join<A, B> {
    a: Option<A>,
    b: Option<B>,
}

impl<A: Ticked + Copy, B: Ticked + Copy> Default for Join<A, B> {
    fn default() -> Self {
        Self { a: None, b: None }
    }
}

impl<A: Ticked + Copy, B: Ticked + Copy> Join<A, B> {
    pub fn put_a(&mut self, a: A) {
        self.a = Some(a);
    }

    pub fn put_b(&mut self, b: B) {
        self.b = Some(b);
    }

    /// Both halves of one tick, once they are there.
    pub fn take(&mut self) -> Option<(A, B)> {
        match (self.a, self.b) {
            (Some(a), Some(b)) if a.tick() == b.tick() => {
                self.a = None;
                self.b = None;
                Some((a, b))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::Stamp;

    fn setpoint(tick: u64) -> Setpoint {
        Setpoint {
            stamp: Stamp::new(tick, tick as f64 * 0.01),
            ..Default::default()
        }
    }

    fn estimate(tick: u64) -> StateEstimate {
        StateEstimate {
            stamp: Stamp::new(tick, tick as f64 * 0.01),
            ..Default::default()
        }
    }

    #[test]
    fn rejects_nan_and_reordered_ticks() {
        let mut check = InputCheck::new("setpoint");
        assert_eq!(check.check(&setpoint(0)), Ok(()));
        assert_eq!(check.check(&setpoint(1)), Ok(()));
        assert_eq!(
            check.check(&setpoint(1)),
            Err(Rejection::OutOfOrder {
                topic: "setpoint",
                tick: 1,
                last: 1
            })
        );
        let mut bad = setpoint(2);
        bad.position[1] = f64::NAN;
        assert_eq!(
            check.check(&bad),
            Err(Rejection::NonFinite {
                topic: "setpoint",
                tick: 2,
                field: "position"
            })
        );
        // The bad message did not advance the stream.
        assert_eq!(check.check(&setpoint(2)), Ok(()));
    }

    #[test]
    fn join_pairs_only_equal_ticks() {
        let mut join = Join::<Setpoint, StateEstimate>::default();
        join.put_a(setpoint(3));
        assert!(join.take().is_none());
        join.put_b(estimate(2));
        assert!(join.take().is_none(), "ticks 3 and 2 must not pair");
        join.put_b(estimate(3));
        let (a, b) = join.take().expect("tick 3 pairs");
        assert_eq!((a.stamp.tick, b.stamp.tick), (3, 3));
        assert!(join.take().is_none(), "a pair is taken once");
    }
}
