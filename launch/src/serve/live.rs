//! The live run, seen by the server: a reader thread joins the live flight's
//! iceoryx2 namespace as one more process of the graph, a subscriber only.
//! It reads the loop's topics with the launcher's own [`Recorder`] (buffers of
//! `RECORDER_BUFFER` samples, safe overflow: if the server falls behind, its
//! oldest samples are overwritten — the loop never waits for it) and
//! broadcasts the rows to the WebSocket clients, and with `--foxglove-port`
//! hands every message to the Foxglove server too. It also carries swap
//! requests to the launcher (iceoryx2 ports cannot leave their thread).

use super::ApiError;
use super::foxglove::Feed;
use super::runs::{RunDir, RunsDir};
use crate::recorder::Recorder;
use anyhow::Result;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::{CallbackProgression, Node, NodeState, SignalHandlingMode, WaitSetBuilder};
use iceoryx2::waitset::WaitSetRunResult;
use quadmpc_services::event_loop::{self, Ending, Next};
use quadmpc_services::namespace;
use quadmpc_services::topic::{Inbox, Ipc, Outbox, Subscription};
use shared_types::api::{LiveMessage, LiveRun};
use shared_types::outputs::TelemetryRow;
use shared_types::services::{
    LOOP_BUFFER, MAX_READERS, RECORDER_BUFFER, SWAP_REPLY, SWAP_REQUEST, TICK,
};
use shared_types::{ControllerKind, SwapReply, SwapRequest, SwapVerdict, Tick};
use std::collections::BTreeMap;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::UnixListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::{Notify, broadcast, oneshot};

/// How often the reader looks for a live run: a lock-step flight does
/// thousands of ticks a second, so do not miss much of its start.
const POLL: Duration = Duration::from_millis(20);
/// How often it re-reads `live.json` while following a flight.
const FOLLOW_POLL: Duration = Duration::from_millis(100);
/// The launcher withdraws `live.json` between flights: a run has ended only
/// when no next flight appears within this.
const NEXT_FLIGHT_GRACE: Duration = Duration::from_secs(3);
/// Rows are sent to clients in batches at most this old.
const BATCH_AGE: Duration = Duration::from_millis(50);
/// Batches a client may fall behind before it loses some.
const CLIENT_BACKLOG: usize = 256;
/// The server's node name in a flight's namespace: readers count each
/// other by it.
const NODE_NAME: &str = "dashboard-server";
/// How often a reader refused for want of a seat tries again (a viewer
/// may have left).
const SEAT_RETRY: Duration = Duration::from_secs(1);
/// Longest a reader waits for the others to take their seats.
const SEAT_LOCK_WAIT: Duration = Duration::from_secs(5);

struct SwapJob {
    kind: ControllerKind,
    reply: oneshot::Sender<Result<String, ApiError>>,
}

/// What the WebSocket handlers share with the reader thread.
pub struct LiveHub {
    events: broadcast::Sender<Arc<LiveMessage>>,
    /// The flight streaming now — its `Flight` message and its rows so far —
    /// so that a client joining mid-flight sees all of it.
    current: Mutex<Vec<Arc<LiveMessage>>>,
    swaps: mpsc::Sender<SwapJob>,
}

impl LiveHub {
    /// The current flight so far, and the messages that follow it.
    pub fn subscribe(&self) -> (Vec<Arc<LiveMessage>>, broadcast::Receiver<Arc<LiveMessage>>) {
        // Under the lock `publish` holds: nothing falls between the two.
        let current = self.current.lock().expect("not poisoned");
        (current.clone(), self.events.subscribe())
    }

    /// Asks the live run's launcher to swap to `kind`.
    pub async fn swap(&self, kind: ControllerKind) -> Result<String, ApiError> {
        let (reply, answer) = oneshot::channel();
        self.swaps
            .send(SwapJob { kind, reply })
            .map_err(|_| ApiError::Unavailable("the server's live reader has stopped".into()))?;
        match tokio::time::timeout(Duration::from_secs(5), answer).await {
            Ok(Ok(result)) => result,
            _ => Err(ApiError::Unavailable(
                "the server's live reader did not answer".into(),
            )),
        }
    }

    fn publish(&self, message: LiveMessage) {
        let message = Arc::new(message);
        let mut current = self.current.lock().expect("not poisoned");
        match *message {
            LiveMessage::Flight { .. } => *current = vec![message.clone()],
            LiveMessage::Rows { .. } => current.push(message.clone()),
            LiveMessage::Ended { .. } => current.clear(),
            LiveMessage::Unavailable { .. } => *current = vec![message.clone()],
        }
        // No receivers is fine: nobody is watching.
        let _ = self.events.send(message);
    }
}

/// The reader thread; stops when `stop` is set or on SIGINT/SIGTERM (which
/// iceoryx2 reports while it waits), then notifies `ended`.
pub struct LiveReader {
    pub hub: Arc<LiveHub>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl LiveReader {
    /// `foxglove`: where the flights' messages go too.
    pub fn spawn(runs: RunsDir, foxglove: Option<Feed>, ended: Arc<Notify>) -> Self {
        let (events, _) = broadcast::channel(CLIENT_BACKLOG);
        let (swaps, jobs) = mpsc::channel();
        let hub = Arc::new(LiveHub {
            events,
            current: Mutex::new(Vec::new()),
            swaps,
        });
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (hub, stop) = (hub.clone(), stop.clone());
            std::thread::Builder::new()
                .name("live-reader".into())
                .spawn(move || {
                    read_live_runs(&runs, foxglove.as_ref(), &hub, &jobs, &stop);
                    ended.notify_one();
                })
                .expect("can spawn a thread")
        };
        Self {
            hub,
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for LiveReader {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn read_live_runs(
    runs: &RunsDir,
    foxglove: Option<&Feed>,
    hub: &LiveHub,
    jobs: &mpsc::Receiver<SwapJob>,
    stop: &AtomicBool,
) {
    // The flight this reader was last refused on (said once, not every retry).
    let mut refused: Option<LiveRun> = None;
    // The flight followed last: its `live.json` outlives its last tick for a
    // while, and joining a namespace the launcher is removing would leave
    // files of it behind.
    let mut finished: Option<LiveRun> = None;
    loop {
        let mut live = None;
        let found = idle(
            jobs,
            stop,
            None,
            ApiError::Conflict("no live run: start one with `quadmpc run`".into()),
            || {
                live = runs.live().filter(|(_, l)| Some(l) != finished.as_ref());
                live.is_some()
            },
        );
        let (Idle::Found, Some((run, record))) = (found, live) else {
            return;
        };
        match follow(&run, &record, foxglove, hub, jobs, stop) {
            Ok(Followed::Terminated) => return,
            Ok(Followed::FlightOver) => finished = Some(record.clone()),
            Ok(Followed::Refused(reason)) => {
                if refused.as_ref() != Some(&record) {
                    eprintln!(
                        "serve: not following flight {} of live run {}: {reason}",
                        record.flight, run.id
                    );
                    refused = Some(record.clone());
                    hub.publish(LiveMessage::Unavailable {
                        run: run.id.clone(),
                        reason: reason.clone(),
                    });
                }
                // Try again soon: on this flight a seat may free up.
                let changed = || run.live_record().is_none_or(|l| l != record);
                let why = ApiError::Unavailable(reason);
                match idle(jobs, stop, Some(SEAT_RETRY), why, changed) {
                    Idle::Stopped => return,
                    Idle::TimedOut => continue,
                    // The flight moved on: as after one followed.
                    Idle::Found => {}
                }
            }
            Err(e) => {
                eprintln!(
                    "serve: cannot follow flight {} of live run {}: {e:#}",
                    record.flight, run.id
                );
                // Wait for the next flight rather than retrying this one in a loop.
                let changed = || run.live_record().is_none_or(|l| l != record);
                if idle(
                    jobs,
                    stop,
                    None,
                    ApiError::Conflict(
                        "the server cannot follow the live flight (see its log)".into(),
                    ),
                    changed,
                ) != Idle::Found
                {
                    return;
                }
            }
        }
        match idle(
            jobs,
            stop,
            Some(NEXT_FLIGHT_GRACE),
            ApiError::Conflict("the live run is between flights: try again".into()),
            || run.live_record().is_some_and(|l| l != record),
        ) {
            Idle::Found => {}
            Idle::TimedOut => hub.publish(LiveMessage::Ended {
                run: run.id.clone(),
            }),
            Idle::Stopped => return,
        }
    }
}

#[derive(Debug, PartialEq)]
enum Idle {
    Found,
    TimedOut,
    /// Asked to stop, or SIGINT/SIGTERM.
    Stopped,
}

/// Waits (checking every `POLL`) until `found` says yes, `timeout` passes or
/// the server stops, answering swap requests meanwhile with `no_swap`. It
/// waits in an iceoryx2 WaitSet: once iceoryx2 is in the process it owns
/// SIGINT/SIGTERM, and reports them only there.
fn idle(
    jobs: &mpsc::Receiver<SwapJob>,
    stop: &AtomicBool,
    timeout: Option<Duration>,
    no_swap: ApiError,
    mut found: impl FnMut() -> bool,
) -> Idle {
    let waitset = match WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
    {
        Ok(w) => w,
        Err(e) => {
            eprintln!("serve: the live reader cannot wait: cannot create a WaitSet: {e:?}");
            return Idle::Stopped;
        }
    };
    // A WaitSet needs an attachment to wait on: the poll interval.
    let _interval = match waitset.attach_interval(POLL) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("serve: the live reader cannot wait: {e:?}");
            return Idle::Stopped;
        }
    };
    let end = timeout.map(|t| Instant::now() + t);
    loop {
        while let Ok(job) = jobs.try_recv() {
            let _ = job.reply.send(Err(no_swap.clone()));
        }
        if stop.load(Ordering::Relaxed) {
            return Idle::Stopped;
        }
        if found() {
            return Idle::Found;
        }
        if end.is_some_and(|e| Instant::now() >= e) {
            return Idle::TimedOut;
        }
        match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL) {
            Ok(WaitSetRunResult::TerminationRequest) => return Idle::Stopped,
            // Another signal only cut the wait short (as in the event loop).
            Ok(_) => {}
            Err(e) => {
                eprintln!("serve: the live reader cannot wait: {e:?}");
                return Idle::Stopped;
            }
        }
    }
}

enum Followed {
    FlightOver,
    Terminated,
    /// Not attached: the flight has its readers already (why, for the clients).
    Refused(String),
}

/// Held while a reader counts the flight's readers and creates its node, so
/// that readers arriving together count each other exactly (a node only
/// shows in the namespace's list once it is made). An abstract Unix socket:
/// no file to leave behind, and it is free again when its holder exits,
/// even by SIGKILL.
fn seat_lock(namespace: &str, stop: &AtomicBool) -> Result<Option<UnixListener>> {
    let name = format!("quadmpc-serve-seats/{namespace}");
    let addr = std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes())?;
    let end = Instant::now() + SEAT_LOCK_WAIT;
    loop {
        match UnixListener::bind_addr(&addr) {
            Ok(lock) => return Ok(Some(lock)),
            Err(e) if e.kind() == std::io::ErrorKind::AddrInUse && Instant::now() < end => {
                if stop.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => {
                anyhow::bail!("cannot take the readers' lock of namespace '{namespace}': {e}")
            }
        }
    }
}

/// The readers of the flight: alive, or dead with ports that could not be
/// freed (a reader killed without leaving: its ports are freed here).
fn readers(namespace: &str) -> Result<usize> {
    let config = namespace::config(namespace)?;
    let is_reader = |details: &Option<iceoryx2::node::NodeDetails>| {
        details
            .as_ref()
            .is_some_and(|d| d.name().as_str() == NODE_NAME)
    };
    let (mut alive, mut dead) = (0, Vec::new());
    Node::<Ipc>::list(&config, |state| {
        match state {
            NodeState::Alive(v) if is_reader(v.details()) => alive += 1,
            NodeState::Dead(v) if is_reader(v.details()) => dead.push(v),
            _ => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("cannot list the nodes of namespace '{namespace}': {e:?}"))?;
    let stuck = dead
        .into_iter()
        .filter(|v| v.clone().try_remove_stale_resources().is_err())
        .count();
    Ok(alive + stuck)
}

/// Streams one flight until it is over (its last tick, or `live.json` moved on).
fn follow(
    run: &RunDir,
    record: &LiveRun,
    foxglove: Option<&Feed>,
    hub: &LiveHub,
    jobs: &mpsc::Receiver<SwapJob>,
    stop: &AtomicBool,
) -> Result<Followed> {
    // Count before making anything: a reader too many must not take a port
    // the loop needs (nor leave a node in a namespace that is going away).
    let Some(seat) = seat_lock(&record.namespace, stop)? else {
        return Ok(Followed::Terminated);
    };
    let others = readers(&record.namespace)?;
    if others >= MAX_READERS {
        return Ok(Followed::Refused(format!(
            "{others} viewers already follow this run (the limit is {MAX_READERS}): try again when one leaves"
        )));
    }
    let node = namespace::node(&record.namespace, NODE_NAME)?;
    drop(seat);
    let mut recorder = Recorder::following(&node, foxglove.map(Feed::flight))?;
    let ticks: Inbox<Tick> = Inbox::open(&node, &TICK, RECORDER_BUFFER)?;
    let swap_requests: Outbox<SwapRequest> = Outbox::open(&node, &SWAP_REQUEST)?;
    let swap_replies: Subscription<SwapReply> =
        Subscription::open(&node, &SWAP_REPLY, LOOP_BUFFER)?;
    hub.publish(LiveMessage::Flight {
        run: run.id.clone(),
        scenario: record.scenario.clone(),
        mode: record.mode.clone(),
        started: record.started.clone(),
        flight: record.flight.clone(),
        kind: record.kind,
    });
    // The reader learns controller kinds from the commands themselves.
    let names = BTreeMap::new();
    let mut batch: Vec<TelemetryRow> = Vec::new();
    let mut batch_since = Instant::now();
    let mut next_poll = Instant::now() + FOLLOW_POLL;
    let mut swap_seq = 0;
    let mut over = false;
    // Rows from before every subscription existed lack parts: start after the first tick seen.
    let mut first_tick: Option<u64> = None;
    let flush = |batch: &mut Vec<TelemetryRow>, since: &mut Instant| {
        if !batch.is_empty() {
            hub.publish(LiveMessage::Rows {
                flight: record.flight.clone(),
                rows: std::mem::take(batch),
                dropped: 0,
            });
        }
        *since = Instant::now();
    };
    // The plant publishes a tick with every true state: waking on ticks is enough.
    let ending = event_loop::run(&[ticks.listener()], || {
        recorder.drain()?;
        while let Some(t) = ticks.receive()? {
            first_tick.get_or_insert(t.stamp.tick);
            over |= t.last != 0;
        }
        recorder.emit(&names, over)?;
        recorder
            .rows
            .retain(|r| first_tick.is_some_and(|f| r.tick > f));
        batch.append(&mut recorder.rows);
        while let Ok(job) = jobs.try_recv() {
            let _ = job.reply.send(request_swap(
                (&swap_requests, &swap_replies),
                &mut swap_seq,
                job.kind,
                run,
                record,
            ));
        }
        let now = Instant::now();
        if now >= next_poll {
            next_poll = now + FOLLOW_POLL;
            over |= run
                .live_record()
                .is_none_or(|l| l.flight != record.flight || l.namespace != record.namespace);
        }
        if over || stop.load(Ordering::Relaxed) {
            flush(&mut batch, &mut batch_since);
            return Ok(Next::Done);
        }
        if now.duration_since(batch_since) >= BATCH_AGE {
            flush(&mut batch, &mut batch_since);
        }
        Ok(Next::WaitUntil((batch_since + BATCH_AGE).min(next_poll)))
    })?;
    Ok(match ending {
        Ending::Terminated => Followed::Terminated,
        Ending::Done => Followed::FlightOver,
    })
}

/// How long the launcher may take to answer a swap request (it reads them
/// on its supervision period, every 10 ms).
const SWAP_REPLY_TIMEOUT: Duration = Duration::from_secs(2);

/// Sends the request and returns the launcher's answer: accepted, or a
/// refusal (409) that says why.
fn request_swap(
    (out, replies): (&Outbox<SwapRequest>, &Subscription<SwapReply>),
    seq: &mut u64,
    kind: ControllerKind,
    run: &RunDir,
    record: &LiveRun,
) -> Result<String, ApiError> {
    *seq += 1;
    // Answers to requests that timed out earlier are stale.
    while replies.receive().map_err(internal)?.is_some() {}
    let reached = out
        .send_counted(SwapRequest {
            seq: *seq,
            controller_kind: kind as u32,
            requester: std::process::id(),
        })
        .map_err(|e| ApiError::Internal(format!("cannot send the swap request: {e:#}")))?;
    if reached == 0 {
        return Err(ApiError::Unavailable(format!(
            "the launcher of run '{}' does not listen for swap requests",
            run.id
        )));
    }
    let until = Instant::now() + SWAP_REPLY_TIMEOUT;
    let verdict = loop {
        if let Some(r) = replies.receive().map_err(internal)?
            && r.seq == *seq
            && r.requester == std::process::id()
        {
            break SwapVerdict::from_u32(r.verdict);
        }
        if Instant::now() > until {
            return Err(ApiError::Unavailable(format!(
                "the launcher of run '{}' did not answer the swap request within {} s",
                run.id,
                SWAP_REPLY_TIMEOUT.as_secs()
            )));
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let what = format!(
        "swap of run '{}' flight {} to {}",
        run.id,
        record.flight,
        kind.label()
    );
    match verdict {
        Some(SwapVerdict::Accepted) => Ok(format!("{what}: {}", SwapVerdict::Accepted.describe())),
        Some(v) => Err(ApiError::Conflict(format!("{what}: {}", v.describe()))),
        None => Err(ApiError::Internal(format!(
            "{what}: an answer this server does not know"
        ))),
    }
}

fn internal(e: anyhow::Error) -> ApiError {
    ApiError::Internal(format!("cannot read the launcher's answer: {e:#}"))
}
