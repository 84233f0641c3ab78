//! The recording's encoding against the messages (bit for bit, every
//! field), against its own descriptor, against damaged input, and a file
//! written and read back whole and cut short.

use super::Recording;
use super::schema::{self, Proto, Recorded};
use super::wire::{Reader, WireType, put_delimited, put_key, put_varint};
use super::writer::{self, FlightRecording};
use prost::Message as _;
use prost_types::FileDescriptorSet;
use prost_types::field_descriptor_proto::{Label, Type};
use shared_types::outputs::EventRecord;
use shared_types::scenario::{FlightPlan, Scenario};
use shared_types::{
    ActuatorCommand, AttitudeCommand, AttitudeTrace, ControlMessage, Handover, ParameterEstimate,
    SensorReading, ServiceStatus, Setpoint, Stamp, StateEstimate, SwapReply, SwapRequest, Tick,
    TrueState, VehicleState,
};
use std::collections::{BTreeMap, BTreeSet};

/// Distinct values that are hard to carry: each call gives a number no
/// other field of the message has, so a field recorded under another's
/// number, or not at all, changes the bits that come back.
struct Extremes {
    doubles: u64,
    u64s: u64,
    u32s: u32,
}

impl Extremes {
    fn new() -> Self {
        Self {
            doubles: 0,
            u64s: 0,
            u32s: 0,
        }
    }

    fn f64(&mut self) -> f64 {
        self.doubles += 1;
        match self.doubles {
            1 => f64::from_bits(0x7ff8_dead_beef_0001),
            2 => -0.0,
            3 => f64::INFINITY,
            4 => f64::NEG_INFINITY,
            5 => f64::MIN_POSITIVE,
            6 => f64::MAX,
            // The smallest subnormal.
            7 => f64::from_bits(1),
            // Then NaNs, each with its own payload, of either sign.
            n if n % 2 == 0 => f64::from_bits(0x7ff8_dead_beef_0000 + n),
            n => f64::from_bits(0xfff0_0000_0000_0000 + n),
        }
    }

    fn u64(&mut self) -> u64 {
        self.u64s += 1;
        u64::MAX - (self.u64s - 1)
    }

    fn u32(&mut self) -> u32 {
        self.u32s += 1;
        u32::MAX - (self.u32s - 1)
    }

    fn f64s<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| self.f64())
    }

    fn stamp(&mut self) -> Stamp {
        Stamp {
            tick: self.u64(),
            sim_time_s: self.f64(),
            compute_ns: self.u64(),
            pid: self.u32(),
            _reserved: 0,
        }
    }
}

// Struct literals without `..Default::default()`: a field added to a
// message does not compile here until it is given a value, and a value
// the `proto!` list does not carry makes the round trip fail.

fn tick(g: &mut Extremes) -> Tick {
    Tick {
        stamp: g.stamp(),
        last: g.u32(),
        _reserved: 0,
    }
}

fn setpoint(g: &mut Extremes) -> Setpoint {
    Setpoint {
        stamp: g.stamp(),
        position: g.f64s(),
        velocity: g.f64s(),
        acceleration: g.f64s(),
        yaw: g.f64(),
        attitude: g.f64s(),
        attitude_only: g.u32(),
        _reserved: 0,
    }
}

fn attitude_command(g: &mut Extremes) -> AttitudeCommand {
    AttitudeCommand {
        stamp: g.stamp(),
        thrust: g.f64(),
        roll: g.f64(),
        pitch: g.f64(),
        yaw: g.f64(),
    }
}

fn actuator_command(g: &mut Extremes) -> ActuatorCommand {
    ActuatorCommand {
        stamp: g.stamp(),
        controller_id: g.u32(),
        controller_kind: g.u32(),
        u: g.f64s(),
        status: g.u32(),
        iterations: g.u32(),
    }
}

fn true_state(g: &mut Extremes) -> TrueState {
    TrueState {
        stamp: g.stamp(),
        state: VehicleState {
            position: g.f64s(),
            velocity: g.f64s(),
            attitude: g.f64s(),
            euler_rates: g.f64s(),
            body_rates: g.f64s(),
            rotor_rpm: g.f64s(),
        },
        applied: g.f64s(),
        active_controller: g.u32(),
        fallback: g.u32(),
        missed_ticks: g.u64(),
        attitude_trace: AttitudeTrace {
            min: g.f64s(),
            max: g.f64s(),
            mean: g.f64s(),
            mean_sq: g.f64s(),
            samples: g.u64(),
            step_s: g.f64(),
        },
    }
}

fn sensor_reading(g: &mut Extremes) -> SensorReading {
    SensorReading {
        stamp: g.stamp(),
        attitude: g.f64s(),
        body_rates: g.f64s(),
        position: g.f64s(),
        applied: g.f64s(),
    }
}

fn state_estimate(g: &mut Extremes) -> StateEstimate {
    StateEstimate {
        stamp: g.stamp(),
        position: g.f64s(),
        velocity: g.f64s(),
        attitude: g.f64s(),
        euler_rates: g.f64s(),
        angular_accel_disturbance: g.f64s(),
        accel_disturbance: g.f64s(),
        applied: g.f64s(),
    }
}

fn parameter_estimate(g: &mut Extremes) -> ParameterEstimate {
    ParameterEstimate {
        stamp: g.stamp(),
        mass_kg: g.f64(),
        inertia_kg_m2: g.f64s(),
        relative_sigma: g.f64s(),
        updates: std::array::from_fn(|_| g.u32()),
    }
}

fn service_status(g: &mut Extremes) -> ServiceStatus {
    ServiceStatus {
        service: g.u32(),
        state: g.u32(),
        pid: g.u32(),
        controller_id: g.u32(),
        tick: g.u64(),
        detail: g.u64(),
    }
}

fn control_message(g: &mut Extremes) -> ControlMessage {
    ControlMessage {
        seq: g.u64(),
        command: g.u32(),
        _reserved: 0,
        at_tick: g.u64(),
    }
}

fn handover(g: &mut Extremes) -> Handover {
    Handover {
        seq: g.u64(),
        to_controller: g.u32(),
        on_time_ticks: g.u32(),
    }
}

fn swap_request(g: &mut Extremes) -> SwapRequest {
    SwapRequest {
        seq: g.u64(),
        controller_kind: g.u32(),
        requester: g.u32(),
    }
}

fn swap_reply(g: &mut Extremes) -> SwapReply {
    SwapReply {
        seq: g.u64(),
        requester: g.u32(),
        verdict: g.u32(),
    }
}

fn event(g: &mut Extremes) -> EventRecord {
    EventRecord {
        flight: "swap-and-kill/circle/lmpc ✈ \"quoted\"".to_string(),
        at_s: g.f64(),
        kind: "kill".to_string(),
        from: "attitude-mpc (nmpc #2)".to_string(),
        to: "attitude-mpc (nmpc #3)".to_string(),
        missed_ticks: g.u64(),
        recovered: true,
        handover_ms: Some(g.f64()),
        detail: "SIGKILL to pid 6501\nat tick 1400".to_string(),
        until_s: Some(g.f64()),
        ticks: Some(g.u64()),
    }
}

/// The bytes of a loop message as it lies in shared memory.
fn bytes_of<T: Copy>(m: &T) -> &[u8] {
    // SAFETY: the messages are `#[repr(C)]` plain data without implicit
    // padding (their `_reserved` words fill it), so every byte is initialised.
    unsafe { std::slice::from_raw_parts((m as *const T).cast::<u8>(), size_of::<T>()) }
}

fn round_trip<M: Proto + Copy>(m: &M) {
    let back = M::decode(&m.encode()).unwrap_or_else(|e| panic!("{}: {e}", M::NAME));
    assert_eq!(
        bytes_of(&back),
        bytes_of(m),
        "{} did not come back bit for bit",
        M::NAME
    );
}

/// The fields of an event record, numbers as their bits.
fn event_bits(e: &EventRecord) -> impl PartialEq + std::fmt::Debug {
    (
        (
            e.flight.clone(),
            e.kind.clone(),
            e.from.clone(),
            e.to.clone(),
        ),
        (e.at_s.to_bits(), e.missed_ticks, e.recovered),
        (e.handover_ms.map(f64::to_bits), e.detail.clone()),
        (e.until_s.map(f64::to_bits), e.ticks),
    )
}

#[test]
fn every_message_comes_back_bit_for_bit() {
    let g = &mut Extremes::new();
    round_trip(&tick(g));
    round_trip(&setpoint(g));
    round_trip(&attitude_command(g));
    round_trip(&actuator_command(g));
    round_trip(&true_state(g));
    round_trip(&sensor_reading(g));
    round_trip(&state_estimate(g));
    round_trip(&parameter_estimate(g));
    round_trip(&service_status(g));
    round_trip(&control_message(g));
    round_trip(&handover(g));
    round_trip(&swap_request(g));
    round_trip(&swap_reply(g));
    let e = event(g);
    assert_eq!(
        event_bits(&EventRecord::decode(&e.encode()).unwrap()),
        event_bits(&e)
    );
}

#[test]
fn an_event_without_its_optional_numbers_keeps_them_absent() {
    let e = EventRecord {
        handover_ms: None,
        until_s: None,
        ticks: None,
        ..event(&mut Extremes::new())
    };
    let back = EventRecord::decode(&e.encode()).unwrap();
    assert_eq!(event_bits(&back), event_bits(&e));
    // And zero is a value, not an absence.
    let zero = EventRecord {
        handover_ms: Some(0.0),
        ticks: Some(0),
        ..e
    };
    let back = EventRecord::decode(&zero.encode()).unwrap();
    assert_eq!((back.handover_ms, back.ticks), (Some(0.0), Some(0)));
}

/// Each message with every field set, encoded, by its protobuf name.
fn every_encoding() -> BTreeMap<&'static str, Vec<u8>> {
    let g = &mut Extremes::new();
    BTreeMap::from([
        (Tick::NAME, tick(g).encode()),
        (Setpoint::NAME, setpoint(g).encode()),
        (AttitudeCommand::NAME, attitude_command(g).encode()),
        (ActuatorCommand::NAME, actuator_command(g).encode()),
        (TrueState::NAME, true_state(g).encode()),
        (SensorReading::NAME, sensor_reading(g).encode()),
        (StateEstimate::NAME, state_estimate(g).encode()),
        (ParameterEstimate::NAME, parameter_estimate(g).encode()),
        (ServiceStatus::NAME, service_status(g).encode()),
        (ControlMessage::NAME, control_message(g).encode()),
        (Handover::NAME, handover(g).encode()),
        (SwapRequest::NAME, swap_request(g).encode()),
        (SwapReply::NAME, swap_reply(g).encode()),
        (EventRecord::NAME, event(g).encode()),
    ])
}

/// The fields of an encoded message, in order: number and wire type.
fn wire_fields(bytes: &[u8]) -> Vec<(u32, WireType)> {
    let mut r = Reader::new(bytes);
    let mut fields = Vec::new();
    while let Some((number, wire)) = r.key().unwrap() {
        r.skip(wire).unwrap();
        fields.push((number, wire));
    }
    fields
}

fn wire_type_of(t: Type, label: Label) -> WireType {
    match (t, label) {
        // proto3 packs repeated numbers.
        (_, Label::Repeated) | (Type::String, _) => WireType::LengthDelimited,
        (Type::Double, _) => WireType::SixtyFourBit,
        (Type::Uint32 | Type::Uint64 | Type::Bool, _) => WireType::Varint,
        (t, _) => panic!("a field of type {t:?}, which our messages do not have"),
    }
}

#[test]
fn the_descriptor_describes_the_encoding() {
    let set = FileDescriptorSet::decode(schema::file_descriptor_set().as_slice()).unwrap();
    assert_eq!(set.file.len(), 1);
    let file = &set.file[0];
    assert_eq!(file.package(), schema::PACKAGE);
    let encodings = every_encoding();
    let described: BTreeSet<&str> = file.message_type.iter().map(|m| m.name()).collect();
    assert_eq!(
        described,
        encodings.keys().copied().collect(),
        "the messages described are those recorded"
    );
    for m in &file.message_type {
        let on_wire = wire_fields(&encodings[m.name()]);
        let expected: Vec<(u32, WireType)> = m
            .field
            .iter()
            .map(|f| (f.number() as u32, wire_type_of(f.r#type(), f.label())))
            .collect();
        assert_eq!(
            on_wire,
            expected,
            "{}: the fields on the wire (number, wire type) and in the descriptor",
            m.name()
        );
        let names: BTreeSet<&str> = m.field.iter().map(|f| f.name()).collect();
        assert_eq!(
            names.len(),
            m.field.len(),
            "{}: a field name twice",
            m.name()
        );
    }
    // Every channel of ours names a message of the descriptor.
    for (topic, name) in schema::channels() {
        let short = name.strip_prefix("quadmpc.").unwrap_or(&name);
        assert!(
            described.contains(short),
            "{topic}: {name} is not described"
        );
    }
}

#[test]
fn unknown_fields_are_skipped() {
    let m = true_state(&mut Extremes::new());
    let mut bytes = Vec::new();
    // A newer writer's fields of every wire type, before and after ours.
    put_key(100, WireType::Varint, &mut bytes);
    put_varint(u64::MAX, &mut bytes);
    put_key(101, WireType::SixtyFourBit, &mut bytes);
    bytes.extend_from_slice(&7u64.to_le_bytes());
    bytes.extend_from_slice(&m.encode());
    put_delimited(102, &mut bytes, |b| b.extend_from_slice(b"newer"));
    put_key(103, WireType::ThirtyTwoBit, &mut bytes);
    bytes.extend_from_slice(&3u32.to_le_bytes());
    let back = TrueState::decode(&bytes).unwrap();
    assert_eq!(bytes_of(&back), bytes_of(&m));
}

/// Every prefix of an encoding decodes without a panic; only those that
/// end between two fields decode at all (protobuf cannot tell them from
/// a message with fewer fields), all others are errors.
fn cut_everywhere<M: Proto>(m: &M) {
    let bytes = m.encode();
    let fields = wire_fields(&bytes).len();
    let whole = (0..=bytes.len())
        .filter(|&n| M::decode(&bytes[..n]).is_ok())
        .count();
    assert_eq!(
        whole,
        fields + 1,
        "{}: prefixes that decode, of {} bytes",
        M::NAME,
        bytes.len()
    );
    // One byte short: the last field's value is cut.
    assert!(M::decode(&bytes[..bytes.len() - 1]).is_err(), "{}", M::NAME);
}

#[test]
fn a_truncated_message_is_an_error() {
    let g = &mut Extremes::new();
    cut_everywhere(&tick(g));
    cut_everywhere(&true_state(g));
    cut_everywhere(&parameter_estimate(g));
    cut_everywhere(&service_status(g));
    cut_everywhere(&event(g));
    let e = TrueState::decode(&true_state(g).encode()[..50]).unwrap_err();
    assert!(
        e.to_string().contains("not a valid protobuf message"),
        "{e}"
    );
}

fn plan() -> FlightPlan {
    let text = include_str!("../../../scenarios/swap-and-kill.toml");
    Scenario::parse(text).unwrap().flights().remove(0)
}

/// What a flight's recorder writes: ticks 0..n of the loop's messages,
/// then a status report and a launcher command with no tick of their own.
fn fly(file: &mut FlightRecording, g: &mut Extremes, ticks: std::ops::Range<u64>) {
    for k in ticks {
        let t = k as f64 * 0.01;
        let mut truth = true_state(g);
        truth.stamp.sim_time_s = t;
        file.true_state(&truth, 1_000 + k).unwrap();
        file.ticked(&tick(g), t, 2_000 + k).unwrap();
        let mut sp = setpoint(g);
        sp.stamp.sim_time_s = t;
        file.setpoint(&sp, 3_000 + k).unwrap();
        file.ticked(&state_estimate(g), t, 4_000 + k).unwrap();
    }
    file.untimed(&service_status(g), 5_000).unwrap();
    file.untimed(&control_message(g), 6_000).unwrap();
}

/// The messages of ours in a recording: topic, log and publish time, data.
fn ours(r: &Recording) -> Vec<(String, u64, u64, Vec<u8>)> {
    let topics: BTreeSet<&str> = schema::channels().into_iter().map(|(t, _)| t).collect();
    r.messages
        .iter()
        .filter(|m| topics.contains(m.topic.as_str()))
        .map(|m| {
            (
                m.topic.clone(),
                m.log_time_ns,
                m.publish_time_ns,
                m.data.clone(),
            )
        })
        .collect()
}

#[test]
fn a_recording_reads_back_with_what_was_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("recordings/flight.mcap");
    let plan = plan();
    let mut file = FlightRecording::create(&path, &plan).unwrap();
    let g = &mut Extremes::new();
    fly(&mut file, g, 0..3);
    let events = [event(g)];
    let lost = BTreeMap::from([
        (TrueState::TOPIC.to_string(), 2),
        (Tick::TOPIC.to_string(), 1),
    ]);
    let summary = file.finish(&events, &lost).unwrap();

    let r = Recording::open(&path).unwrap();
    assert!(!r.truncated);
    // 3 ticks of 5 messages (true state, its pose, tick, setpoint,
    // estimate), 2 untimed, 1 event, 2 paths.
    assert_eq!(r.messages.len(), 3 * 5 + 2 + 1 + 2);
    assert_eq!(summary.messages, r.messages.len() as u64);
    assert_eq!(summary.bytes, std::fs::metadata(&path).unwrap().len());
    assert_eq!(summary.lost_messages, 3);
    assert_eq!(r.lost_messages(), Some(3));
    assert_eq!(r.flight("flight"), Some(plan.name.as_str()));
    assert_eq!(r.flight("ticks"), Some(plan.ticks().to_string().as_str()));

    // The same messages, written again the same way, as the file has them.
    let g = &mut Extremes::new();
    let truths: Vec<TrueState> = r.all().unwrap();
    assert_eq!(truths.len(), 3);
    for (k, m) in truths.iter().enumerate() {
        let mut expected = true_state(g);
        expected.stamp.sim_time_s = k as f64 * 0.01;
        assert_eq!(bytes_of(m), bytes_of(&expected), "true state {k}");
        tick(g);
        setpoint(g);
        state_estimate(g);
    }
    let (status, sent) = r.decoded::<ServiceStatus>().unwrap().remove(0);
    assert_eq!(bytes_of(&status), bytes_of(&service_status(g)));
    assert_eq!(sent, 5_000);
    let events_back: Vec<EventRecord> = r.all().unwrap();
    assert_eq!(events_back.len(), 1);
    assert_eq!(event_bits(&events_back[0]), event_bits(&events[0]));

    // Log time is sim time; an untimed message takes the newest tick's.
    let times: Vec<(String, u64, u64)> = ours(&r)
        .into_iter()
        .map(|(topic, log, publish, _)| (topic, log, publish))
        .take(4)
        .collect();
    assert_eq!(
        times,
        [
            (TrueState::TOPIC.to_string(), 0, 1_000),
            (Tick::TOPIC.to_string(), 0, 2_000),
            (Setpoint::TOPIC.to_string(), 0, 3_000),
            (StateEstimate::TOPIC.to_string(), 0, 4_000),
        ]
    );
    let control = r
        .messages
        .iter()
        .find(|m| m.topic == ControlMessage::TOPIC)
        .unwrap();
    assert_eq!(control.log_time_ns, writer::nanos(0.02));
    // The vehicle's pose per true state, the paths once each.
    let count = |topic: &str| r.messages.iter().filter(|m| m.topic == topic).count();
    assert_eq!(count(writer::POSE), 3);
    assert_eq!(count(writer::REFERENCE_PATH), 1);
    assert_eq!(count(writer::FLOWN_PATH), 1);
    assert!(
        r.require_complete()
            .unwrap_err()
            .to_string()
            .contains("lost 3"),
        "a recording with losses cannot be verified"
    );
}

#[test]
fn a_recording_cut_after_a_flush_keeps_what_was_flushed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    let mut file = FlightRecording::create(&path, &plan()).unwrap();
    let g = &mut Extremes::new();
    fly(&mut file, g, 0..4);
    file.flush().unwrap();
    let flushed = std::fs::metadata(&path).unwrap().len();
    fly(&mut file, g, 4..8);
    file.finish(&[], &BTreeMap::new()).unwrap();
    let whole = Recording::open(&path).unwrap();
    whole.require_complete().unwrap();
    // What was written before the flush: 4 ticks and the 2 untimed messages.
    let before: Vec<_> = ours(&whole).into_iter().take(4 * 4 + 2).collect();

    let bytes = std::fs::read(&path).unwrap();
    // As a killed launcher leaves it (the file ends at the flush), and cut
    // inside the next record.
    for (name, end) in [("killed.mcap", flushed), ("cut.mcap", flushed + 5)] {
        let cut = dir.path().join(name);
        std::fs::write(&cut, &bytes[..end as usize]).unwrap();
        let r = Recording::open(&cut).unwrap();
        assert!(r.truncated, "{name}");
        assert_eq!(ours(&r), before, "{name}");
        let refused = r.require_complete().unwrap_err().to_string();
        assert!(
            refused.contains(&cut.display().to_string()) && refused.contains("ends before"),
            "{refused}"
        );
    }
}
