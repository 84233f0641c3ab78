//! Which MPC instance flies, and swapping it: live requests and their
//! verdicts, the one slot a swap waits in while another is under way, the
//! new instance's start, and the handover to it (docs/reliability.md,
//! "Swaps, one at a time").

use super::Flight;
use super::life::Stage;
use anyhow::Result;
use iceoryx2::prelude::Node;
use quadmpc_services::topic::{Inbox, Ipc, Outbox, monotonic_ns};
use shared_types::scenario::Event;
use shared_types::services::{HANDOVER, SWAP_REPLY};
use shared_types::{ControllerKind, Handover, ServiceKind, SwapReply, SwapRequest, SwapVerdict};
use std::collections::BTreeMap;
use std::time::Instant;

pub(super) struct Swaps {
    handover: Outbox<Handover>,
    replies: Outbox<SwapReply>,
    handover_seq: u64,
    /// Controller kind of every MPC instance id.
    pub(super) names: BTreeMap<u32, ControllerKind>,
    /// The MPC instance that should fly.
    pub(super) want: u32,
    /// The instance a Handover is outstanding for.
    handing_over: Option<u32>,
    /// When the last Handover for each instance was sent.
    pub(super) handover_sent: BTreeMap<u32, Instant>,
    /// A swap waiting for the one under way to finish.
    queued: Option<ControllerKind>,
    /// Lock-step: the swap from the queue that is on the schedule, not
    /// applied yet.
    scheduled: Option<ControllerKind>,
}

impl Swaps {
    pub(super) fn open(node: &Node<Ipc>) -> Result<Self> {
        Ok(Self {
            handover: Outbox::open(node, &HANDOVER)?,
            replies: Outbox::open(node, &SWAP_REPLY)?,
            handover_seq: 0,
            names: BTreeMap::new(),
            want: 0,
            handing_over: None,
            handover_sent: BTreeMap::new(),
            queued: None,
            scheduled: None,
        })
    }

    /// A new MPC instance (`kind`, id) is the one that should fly.
    pub(super) fn adopt(&mut self, (kind, id): (ControllerKind, u32)) {
        self.names.insert(id, kind);
        self.want = id;
    }

    /// Asks the plant to apply the wanted instance once it has answered on
    /// time for `on_time_ticks` ticks.
    /// Returns what was sent, for the recording.
    pub(super) fn send_handover(&mut self, on_time_ticks: u32) -> Result<Handover> {
        self.handover_seq += 1;
        let handover = Handover {
            seq: self.handover_seq,
            to_controller: self.want,
            on_time_ticks,
        };
        self.handover.send(handover)?;
        self.handing_over = Some(self.want);
        self.handover_sent.insert(self.want, Instant::now());
        Ok(handover)
    }

    /// What flies once the swaps under way and waiting are done.
    fn target(&self) -> Option<ControllerKind> {
        self.queued
            .or(self.scheduled)
            .or(self.names.get(&self.want).copied())
    }
}

impl Flight<'_> {
    /// Live swap requests (`quadmpc serve`'s `/api/swap`): each is answered,
    /// and one that is accepted becomes a swap at the current sim time. One
    /// swap at a time: a request while one is under way is refused (the
    /// viewer may ask again), so no burst of requests can start more MPC
    /// processes than the topics have ports for.
    pub(super) fn read_swap_requests(&mut self, requests: &Inbox<SwapRequest>) -> Result<()> {
        while let Some((r, sent)) = requests.receive_sent()? {
            self.recorder.record_untimed(&r, sent)?;
            let verdict = self.judge_swap(r.controller_kind);
            if verdict == SwapVerdict::Accepted {
                let kind = ControllerKind::from_u32(r.controller_kind).expect("judged");
                self.swaps.queued = Some(kind);
            } else {
                eprintln!("launcher: swap request {r:?}: {}", verdict.describe());
            }
            let reply = SwapReply {
                seq: r.seq,
                requester: r.requester,
                verdict: verdict as u32,
            };
            self.swaps.replies.send(reply)?;
            self.recorder.record_untimed(&reply, monotonic_ns())?;
        }
        Ok(())
    }

    fn judge_swap(&self, kind: u32) -> SwapVerdict {
        let Some(kind) = ControllerKind::from_u32(kind).filter(|k| ControllerKind::MPC.contains(k))
        else {
            return SwapVerdict::NotAnMpc;
        };
        if self.stage != Stage::Flying {
            return SwapVerdict::NotFlying;
        }
        let same_rate = self
            .ctx
            .plan
            .settings_for(kind)
            .is_some_and(|s| s.ts_s == self.ctx.plan.ts_s());
        if !same_rate {
            return SwapVerdict::OtherSampleTime;
        }
        if self.swaps.target() == Some(kind) {
            return SwapVerdict::AlreadyFlying;
        }
        if self.swap_in_progress() || self.swaps.queued.is_some() {
            return SwapVerdict::InProgress;
        }
        SwapVerdict::Accepted
    }

    /// A new MPC instance has not taken over yet, or an old one has not
    /// exited yet (the fallback flying after a crash counts too).
    fn swap_in_progress(&self) -> bool {
        let want = self.swaps.want;
        self.swaps.scheduled.is_some()
            || self.active() != Some(want)
            || self
                .graph
                .procs
                .iter()
                .any(|p| p.alive() && p.controller.is_some_and(|(_, id)| id != want))
    }

    /// Starts the swap that waited for the one before it. Lock-step: as a
    /// scenario event on the next tick, so the clock holds for it.
    pub(super) fn start_queued_swap(&mut self) -> Result<()> {
        if self.swap_in_progress() {
            return Ok(());
        }
        let Some(to) = self.swaps.queued.take() else {
            return Ok(());
        };
        if !self.lock_step() {
            return self.apply_swap(to, self.sim_time());
        }
        self.schedule.add(Event {
            at: (self.tick() + 1) as f64 * self.ctx.plan.ts_s(),
            swap: Some(to),
            kill: None,
            freeze: None,
        });
        self.swaps.scheduled = Some(to);
        self.request_hold()
    }

    /// A swap's event: the new MPC started in shadow mode until the
    /// handover — or, during another swap, queued; to what flies, recorded.
    pub(super) fn apply_swap(&mut self, to: ControllerKind, at_s: f64) -> Result<()> {
        // Whichever swap comes now, the scheduled one is among them.
        self.swaps.scheduled = None;
        if self.swaps.target() == Some(to) {
            self.not_started(at_s, to, format!("{to} flies already (or is next)"));
            return Ok(());
        }
        if self.swap_in_progress() {
            // One swap at a time; of several waiting, the latest wins.
            if let Some(before) = self.swaps.queued.replace(to) {
                self.not_started(
                    at_s,
                    before,
                    format!("replaced by the swap to {to} while another swap was under way"),
                );
            }
            return Ok(());
        }
        let from = self
            .graph
            .living(ServiceKind::AttitudeMpc, Some(self.swaps.want))
            .map(|i| self.graph.procs[i].describe());
        let new = self.graph.spawn(ServiceKind::AttitudeMpc, Some(to))?;
        let (_, id) = self.graph.procs[new].controller.expect("an MPC");
        self.swaps.adopt((to, id));
        let record = self.record(
            at_s,
            "swap",
            from.unwrap_or_else(|| "fallback-pd".into()),
            String::new(),
        );
        self.logbook.events[record].to = self.graph.procs[new].describe();
        self.logbook.await_recovery(record, id, new);
        self.schedule.resume_after_ready(new);
        Ok(())
    }

    /// A swap still waiting when the flight ends is recorded as not
    /// started: a request is never lost without a trace.
    pub(super) fn drop_queued_swap(&mut self) {
        if let Some(to) = self.swaps.queued.take() {
            let why = "the flight ended before the swap under way was done".to_string();
            self.not_started(self.sim_time(), to, why);
        }
    }

    /// Records a swap to `to` that was not started, and why.
    fn not_started(&mut self, at_s: f64, to: ControllerKind, why: String) {
        let record = self.record(at_s, "swap", String::new(), format!("not started: {why}"));
        self.logbook.events[record].to = to.name().into();
    }

    /// Asks the plant to apply the wanted MPC once it is ready; retires the
    /// others once it flies.
    pub(super) fn hand_over(&mut self) -> Result<()> {
        let Some(active) = self.active() else {
            return Ok(());
        };
        if active == self.swaps.want {
            self.swaps.handing_over = None;
            self.retire_unwanted();
            return Ok(());
        }
        let ready = self
            .graph
            .living(ServiceKind::AttitudeMpc, Some(self.swaps.want))
            .is_some_and(|i| self.graph.procs[i].ready);
        if ready && self.swaps.handing_over != Some(self.swaps.want) {
            self.send_handover(self.ctx.plan.graph.handover_on_time_ticks)?;
        }
        Ok(())
    }

    fn retire_unwanted(&mut self) {
        let want = self.swaps.want;
        for i in 0..self.graph.procs.len() {
            let p = &self.graph.procs[i];
            if p.alive() && !p.retiring && p.controller.is_some_and(|(_, id)| id != want) {
                self.graph.retire(i);
            }
        }
    }
}
