//! Which controller instance flies the vehicle: the plant applies only the
//! active instance's command (id 0 is its own fallback controller), and hands
//! over to a new instance only after it has answered on time for N
//! consecutive ticks while shadowing the active one (bumpless swap).

use crate::checks::Rejection;
use shared_types::Handover;

/// Id of the plant's permanent fallback controller.
pub const FALLBACK_ID: u32 = 0;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pending {
    pub to: u32,
    pub needed: u32,
    pub on_time: u32,
}

#[derive(Debug, Clone, Default)]
pub struct Authority {
    active: u32,
    pending: Option<Pending>,
    last_seq: Option<u64>,
}

impl Authority {
    /// Starts with the fallback flying; the launcher hands over to the first
    /// MPC before the flight starts.
    pub fn new() -> Self {
        Self::default()
    }

    pub fn active(&self) -> u32 {
        self.active
    }

    pub fn pending(&self) -> Option<Pending> {
        self.pending
    }

    /// A handover request. Requests are idempotent by sequence number (the
    /// topic keeps a history of one). `on_time_ticks == 0` switches at once;
    /// a request for the active instance cancels a pending handover.
    pub fn request(&mut self, h: &Handover) -> Result<(), Rejection> {
        if self.last_seq.is_some_and(|s| h.seq <= s) {
            return Ok(());
        }
        if h.to_controller == FALLBACK_ID {
            return Err(Rejection::HandoverToFallback);
        }
        self.last_seq = Some(h.seq);
        if h.to_controller == self.active {
            self.pending = None;
        } else if h.on_time_ticks == 0 {
            self.active = h.to_controller;
            self.pending = None;
        } else {
            self.pending = Some(Pending {
                to: h.to_controller,
                needed: h.on_time_ticks,
                on_time: 0,
            });
        }
        Ok(())
    }

    /// How the pending instance did this tick. Returns `true` when it has
    /// now answered on time often enough and becomes the active one.
    pub fn pending_answered(&mut self, on_time: bool) -> bool {
        let Some(p) = self.pending.as_mut() else {
            return false;
        };
        p.on_time = if on_time { p.on_time + 1 } else { 0 };
        if p.on_time >= p.needed {
            self.active = p.to;
            self.pending = None;
            return true;
        }
        false
    }

    /// The active instance fell silent: the fallback flies until a handover.
    /// A pending handover stays pending.
    pub fn fall_back(&mut self) {
        self.active = FALLBACK_ID;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn handover(seq: u64, to: u32, n: u32) -> Handover {
        Handover {
            seq,
            to_controller: to,
            on_time_ticks: n,
        }
    }

    #[test]
    fn switches_only_after_n_consecutive_on_time_answers() {
        let mut a = Authority::new();
        a.request(&handover(1, 1, 0)).unwrap();
        assert_eq!(a.active(), 1);
        a.request(&handover(2, 2, 3)).unwrap();
        assert!(!a.pending_answered(true));
        assert!(!a.pending_answered(true));
        assert!(
            !a.pending_answered(false),
            "a late answer restarts the count"
        );
        assert!(!a.pending_answered(true));
        assert!(!a.pending_answered(true));
        assert_eq!(a.active(), 1);
        assert!(a.pending_answered(true));
        assert_eq!(a.active(), 2);
        assert_eq!(a.pending(), None);
    }

    #[test]
    fn replayed_requests_are_ignored_and_fallback_is_not_a_target() {
        let mut a = Authority::new();
        a.request(&handover(5, 1, 0)).unwrap();
        a.fall_back();
        assert_eq!(a.active(), FALLBACK_ID);
        // The same request seen again (history) must not re-activate a dead instance.
        a.request(&handover(5, 1, 0)).unwrap();
        assert_eq!(a.active(), FALLBACK_ID);
        assert_eq!(
            a.request(&handover(6, 0, 0)),
            Err(Rejection::HandoverToFallback)
        );
    }

    #[test]
    fn pending_survives_a_fallback_and_can_be_cancelled() {
        let mut a = Authority::new();
        a.request(&handover(1, 1, 0)).unwrap();
        a.request(&handover(2, 2, 2)).unwrap();
        a.fall_back();
        assert_eq!(a.pending().map(|p| p.to), Some(2));
        a.request(&handover(3, 9, 2)).unwrap();
        assert_eq!(
            a.pending().map(|p| p.to),
            Some(9),
            "a newer request replaces the pending one"
        );
        a.fall_back();
        a.request(&handover(4, 1, 2)).unwrap();
        assert!(!a.pending_answered(true));
        assert!(a.pending_answered(true));
        assert_eq!(a.active(), 1);
        a.request(&handover(5, 7, 2)).unwrap();
        a.request(&handover(6, 1, 2)).unwrap();
        assert_eq!(
            a.pending(),
            None,
            "a request for the active instance cancels the pending one"
        );
    }
}
