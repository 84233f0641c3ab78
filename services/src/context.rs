//! Latest-value inputs: the graph table's `context` topics, read without a
//! listener, so a send neither wakes nor is waited for. A service takes the
//! last sample of the tick it answers or an earlier one; a sample of a later
//! tick (a writer already ahead in real time) waits for its tick, so both
//! runners use the same sample at the same tick.

use crate::checks::{InputCheck, Rejection, Ticked};
use crate::topic::{Ipc, Message, Subscription};
use anyhow::Result;
use iceoryx2::prelude::Node;
use shared_types::Finite;
use shared_types::services::{LOOP_BUFFER, Topic};
use std::collections::VecDeque;

/// The newest sample of a context topic, as of a tick.
pub struct Latest<T: Message> {
    subscription: Subscription<T>,
    check: InputCheck,
    /// Received, of ticks not answered yet (oldest first), at most
    /// [`LOOP_BUFFER`].
    ahead: VecDeque<T>,
    current: Option<T>,
}

impl<T: Message + Finite + Ticked> Latest<T> {
    pub(crate) fn open(node: &Node<Ipc>, topic: &Topic) -> Result<Self> {
        Ok(Self {
            subscription: Subscription::open(node, topic, LOOP_BUFFER)?,
            check: InputCheck::new(topic.name),
            ahead: VecDeque::with_capacity(LOOP_BUFFER),
            current: None,
        })
    }

    /// The last sample of tick ≤ `tick`, if any has come. Every sample is
    /// checked first; a bad one goes to `reject` and is never used.
    pub fn at(
        &mut self,
        tick: u64,
        mut reject: impl FnMut(&Rejection) -> Result<()>,
    ) -> Result<Option<T>> {
        while let Some(m) = self.subscription.receive()? {
            if let Err(why) = self.check.check(&m) {
                reject(&why)?;
                continue;
            }
            // A reader this far behind (real time, a stuck input) takes
            // the oldest it holds rather than holding without bound.
            if self.ahead.len() == LOOP_BUFFER {
                self.current = self.ahead.pop_front();
            }
            self.ahead.push_back(m);
        }
        while let Some(m) = self.ahead.pop_front_if(|m| m.tick() <= tick) {
            self.current = Some(m);
        }
        Ok(self.current)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::namespace;
    use crate::topic::Outbox;
    use shared_types::services::PARAMETERS;
    use shared_types::{ParameterEstimate, Stamp};

    fn estimate(tick: u64, mass_kg: f64) -> ParameterEstimate {
        ParameterEstimate {
            stamp: Stamp::new(tick, tick as f64 * 0.01),
            mass_kg,
            ..Default::default()
        }
    }

    /// The test's namespace, removed when it ends, passed or not.
    struct Scratch(String);

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = namespace::remove(&self.0);
        }
    }

    #[test]
    fn the_latest_sample_of_the_tick_or_before_later_ones_wait_bad_ones_never_used() {
        let scratch = Scratch(format!("context-{}", std::process::id()));
        let ns = &scratch.0;
        {
            let node = namespace::node(ns, "test").unwrap();
            let out = Outbox::<ParameterEstimate>::open(&node, &PARAMETERS).unwrap();
            let mut latest = Latest::<ParameterEstimate>::open(&node, &PARAMETERS).unwrap();
            let mut rejected = Vec::new();
            let mut at = |latest: &mut Latest<ParameterEstimate>, tick| {
                latest
                    .at(tick, |why| {
                        rejected.push(why.tick());
                        Ok(())
                    })
                    .unwrap()
                    .map(|p| p.stamp.tick)
            };
            assert_eq!(at(&mut latest, 5), None, "nothing came yet");
            for tick in 1..=3 {
                out.send(estimate(tick, 1.0)).unwrap();
            }
            assert_eq!(at(&mut latest, 2), Some(2));
            assert_eq!(at(&mut latest, 2), Some(2), "tick 3 waits for its tick");
            out.send(estimate(4, f64::NAN)).unwrap();
            out.send(estimate(5, 1.0)).unwrap();
            assert_eq!(at(&mut latest, 4), Some(3), "the bad tick 4 is never used");
            assert_eq!(at(&mut latest, 9), Some(5));
            assert_eq!(rejected, [4]);
        }
    }
}
