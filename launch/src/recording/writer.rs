//! Writes a flight's recording: every message of every recorded topic as
//! it came off the bus (a message with a non-finite number too, which the
//! telemetry CSV drops), the launcher's own commands, the event records,
//! and for Foxglove's 3D panel the vehicle's pose as a frame transform and
//! the reference and flown paths.
//!
//! Log time is the message's sim time (a tick's messages share it; what
//! has no tick of its own, a status report or a launcher command, takes the
//! newest tick's), so a viewer's timeline is the flight's; publish time is
//! the sender's monotonic clock when it sent the message, ns.

use super::schema::{self, EVENTS, Proto, Recorded};
use anyhow::{Context, Result};
use foxglove::Encode as _;
use foxglove::messages::{FrameTransform, Pose, PosesInFrame, Quaternion, Timestamp, Vector3};
use mcap::records::{MessageHeader, Metadata};
use shared_types::outputs::{EventRecord, RecordingSummary};
use shared_types::scenario::FlightPlan;
use shared_types::{Setpoint, TrueState, frames};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Foxglove channels: the vehicle's pose, the paths.
pub const POSE: &str = "tf";
pub const REFERENCE_PATH: &str = "reference-path";
pub const FLOWN_PATH: &str = "flown-path";
/// Frames of the transform: the world (z up, docs/conventions.md) and the body.
pub const WORLD_FRAME: &str = "world";
pub const BODY_FRAME: &str = "body";
/// Metadata records: the flight at the start, what was lost at the end.
pub const FLIGHT_METADATA: &str = "quadmpc.flight";
pub const LOSSES_METADATA: &str = "quadmpc.losses";

/// A sim time as MCAP's nanoseconds; a time no clock can have (negative,
/// NaN from a hostile message) is 0.
pub fn nanos(t_s: f64) -> u64 {
    if t_s.is_finite() && t_s > 0.0 {
        (t_s * 1e9).round() as u64
    } else {
        0
    }
}

fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn pose(position: [f64; 3], attitude: [f64; 3]) -> Pose {
    let [x, y, z, w] = frames::quaternion(attitude);
    Pose {
        position: Some(Vector3 {
            x: position[0],
            y: position[1],
            z: position[2],
        }),
        orientation: Some(Quaternion { x, y, z, w }),
    }
}

/// The vehicle's pose from the plant's state, as the transform world → body
/// at its sim time: what a recording and a live Foxglove view both show.
pub fn body_transform(m: &TrueState) -> FrameTransform {
    let p = pose(m.state.position, m.state.attitude);
    FrameTransform {
        timestamp: Some(stamp(nanos(m.stamp.sim_time_s))),
        parent_frame_id: WORLD_FRAME.to_string(),
        child_frame_id: BODY_FRAME.to_string(),
        translation: p.position,
        rotation: p.orientation,
    }
}

/// A message of Foxglove's schemas, as protobuf.
pub fn encode_foxglove(m: &impl foxglove::Encode) -> Result<Vec<u8>> {
    let mut data = Vec::with_capacity(m.encoded_len().unwrap_or(128));
    m.encode(&mut data)
        .map_err(|e| anyhow::anyhow!("cannot encode a Foxglove message: {e}"))?;
    Ok(data)
}

/// Where the recorder hands every message it drains, as it came off the
/// bus: the flight's file, or the Foxglove clients of a live flight.
pub trait Sink {
    /// A message of one tick, at its sim time.
    fn ticked<M: Recorded>(&mut self, m: &M, sim_time_s: f64, sent_ns: u64) -> Result<()>;

    /// The plant's state, and the vehicle's pose from it ([`body_transform`]).
    fn true_state(&mut self, m: &TrueState, sent_ns: u64) -> Result<()>;

    fn setpoint(&mut self, m: &Setpoint, sent_ns: u64) -> Result<()> {
        self.ticked(m, m.stamp.sim_time_s, sent_ns)
    }
}

pub struct FlightRecording {
    out: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
    /// Sim time of the newest true state, ns.
    now_ns: u64,
    /// Control ticks of the flight.
    ticks: u64,
    reference: Vec<Pose>,
    flown: Vec<Pose>,
    messages: u64,
}

impl FlightRecording {
    /// Creates `path` (and its directory) for the flight of `plan`.
    pub fn create(path: &Path, plan: &FlightPlan) -> Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut out = mcap::WriteOptions::new()
            .compression(None)
            .library(format!("quadmpc {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .with_context(|| format!("cannot start {}", path.display()))?;
        let ours = schema::file_descriptor_set();
        let mut channels = BTreeMap::new();
        let no_metadata = BTreeMap::new();
        for (topic, name) in schema::channels() {
            let schema = out.add_schema(&name, "protobuf", &ours)?;
            channels.insert(
                topic,
                out.add_channel(schema, topic, "protobuf", &no_metadata)?,
            );
        }
        let mut foxglove = |topic: &'static str, s: foxglove::Schema| -> Result<()> {
            let schema = out.add_schema(&s.name, &s.encoding, &s.data)?;
            channels.insert(
                topic,
                out.add_channel(schema, topic, "protobuf", &no_metadata)?,
            );
            Ok(())
        };
        foxglove(
            POSE,
            FrameTransform::get_schema().expect("a Foxglove schema"),
        )?;
        for topic in [REFERENCE_PATH, FLOWN_PATH] {
            foxglove(
                topic,
                PosesInFrame::get_schema().expect("a Foxglove schema"),
            )?;
        }
        out.write_metadata(&Metadata {
            name: FLIGHT_METADATA.to_string(),
            metadata: BTreeMap::from([
                ("flight".to_string(), plan.name.clone()),
                ("scenario".to_string(), plan.scenario.clone()),
                ("controller".to_string(), plan.controller.name().to_string()),
                ("mode".to_string(), plan.graph.mode.name().to_string()),
                ("ts_s".to_string(), plan.ts_s().to_string()),
                ("ticks".to_string(), plan.ticks().to_string()),
            ]),
        })?;
        Ok(Self {
            out,
            path: path.to_path_buf(),
            channels,
            sequence: 0,
            now_ns: 0,
            ticks: plan.ticks(),
            reference: Vec::new(),
            flown: Vec::new(),
            messages: 0,
        })
    }

    fn write_raw(&mut self, topic: &str, log_ns: u64, publish_ns: u64, data: &[u8]) -> Result<()> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: self.channels[topic],
            sequence: self.sequence,
            log_time: log_ns,
            publish_time: publish_ns,
        };
        self.out
            .write_to_known_channel(&header, data)
            .with_context(|| format!("cannot write to {}", self.path.display()))?;
        self.messages += 1;
        Ok(())
    }

    fn write_foxglove(
        &mut self,
        topic: &str,
        log_ns: u64,
        m: &impl foxglove::Encode,
    ) -> Result<()> {
        self.write_raw(topic, log_ns, log_ns, &encode_foxglove(m)?)
    }

    /// A message of one tick, at its sim time.
    pub fn ticked<M: Recorded>(&mut self, m: &M, sim_time_s: f64, sent_ns: u64) -> Result<()> {
        self.write_raw(M::TOPIC, nanos(sim_time_s), sent_ns, &m.encode())
    }

    /// A message with no tick of its own, at the newest tick's time.
    pub fn untimed<M: Recorded>(&mut self, m: &M, sent_ns: u64) -> Result<()> {
        self.write_raw(M::TOPIC, self.now_ns, sent_ns, &m.encode())
    }

    /// The plant's state, and the vehicle's pose from it.
    pub fn true_state(&mut self, m: &TrueState, sent_ns: u64) -> Result<()> {
        let ns = nanos(m.stamp.sim_time_s);
        self.ticked(m, m.stamp.sim_time_s, sent_ns)?;
        self.now_ns = self.now_ns.max(ns);
        let tf = body_transform(m);
        self.write_foxglove(POSE, ns, &tf)?;
        self.flown.push(Pose {
            position: tf.translation,
            orientation: tf.rotation,
        });
        Ok(())
    }

    pub fn setpoint(&mut self, m: &Setpoint, sent_ns: u64) -> Result<()> {
        self.ticked(m, m.stamp.sim_time_s, sent_ns)?;
        // The path of the flight's ticks: whether the trajectory answered
        // the plant's last state before the Stop is a race.
        if m.stamp.tick < self.ticks {
            self.reference.push(pose(m.position, [0.0, 0.0, m.yaw]));
        }
        Ok(())
    }

    /// Flushes what is written so far to the file: a launcher killed later
    /// leaves it readable up to here.
    pub fn flush(&mut self) -> Result<()> {
        self.out
            .flush()
            .with_context(|| format!("cannot write {}", self.path.display()))
    }

    /// Ends the file: the event records, the paths (at the flight's start,
    /// so a viewer shows them throughout), what was lost, the index.
    pub fn finish(
        mut self,
        events: &[EventRecord],
        lost: &BTreeMap<String, u64>,
    ) -> Result<RecordingSummary> {
        for e in events {
            self.write_raw(EVENTS, nanos(e.at_s), nanos(e.at_s), &e.encode())?;
        }
        for (topic, poses) in [
            (REFERENCE_PATH, std::mem::take(&mut self.reference)),
            (FLOWN_PATH, std::mem::take(&mut self.flown)),
        ] {
            let path = PosesInFrame {
                timestamp: Some(stamp(0)),
                frame_id: WORLD_FRAME.to_string(),
                poses,
            };
            self.write_foxglove(topic, 0, &path)?;
        }
        let lost_messages: u64 = lost.values().sum();
        let mut metadata: BTreeMap<String, String> = lost
            .iter()
            .map(|(topic, n)| (topic.clone(), n.to_string()))
            .collect();
        metadata.insert("total".to_string(), lost_messages.to_string());
        self.out.write_metadata(&Metadata {
            name: LOSSES_METADATA.to_string(),
            metadata,
        })?;
        let cannot = || format!("cannot finish {}", self.path.display());
        self.out.finish().with_context(cannot)?;
        let mut file = self.out.into_inner();
        std::io::Write::flush(&mut file).with_context(cannot)?;
        let bytes = file.get_ref().metadata().map_or(0, |m| m.len());
        Ok(RecordingSummary {
            messages: self.messages,
            bytes,
            lost_messages,
        })
    }
}

// Inherent methods too: callers of the file need not import the trait.
impl Sink for FlightRecording {
    fn ticked<M: Recorded>(&mut self, m: &M, sim_time_s: f64, sent_ns: u64) -> Result<()> {
        FlightRecording::ticked(self, m, sim_time_s, sent_ns)
    }

    fn true_state(&mut self, m: &TrueState, sent_ns: u64) -> Result<()> {
        FlightRecording::true_state(self, m, sent_ns)
    }

    fn setpoint(&mut self, m: &Setpoint, sent_ns: u64) -> Result<()> {
        FlightRecording::setpoint(self, m, sent_ns)
    }
}
