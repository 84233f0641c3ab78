//! Our messages as protobuf: each message's fields listed once (in
//! [`proto!`]), from which its encoder, its decoder and its descriptor are
//! made, so the three cannot disagree. Doubles travel as 64-bit
//! little-endian words, so NaN, ±inf and every payload survive, and
//! integers as varints (all of u64). The `_reserved` padding of the
//! `#[repr(C)]` messages is not recorded; it is always 0.

use super::wire::{self, DecodeError, Reader, WireType, put_delimited, put_key, put_varint};
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet,
    OneofDescriptorProto,
};
use shared_types::outputs::EventRecord;
use shared_types::services;
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControlMessage, Handover, ParameterEstimate, SensorReading,
    ServiceStatus, Setpoint, StateEstimate, SwapReply, SwapRequest, Tick, TrueState,
};

/// Protobuf package of our messages.
pub const PACKAGE: &str = "quadmpc";
/// The file that declares them, inside the schema's FileDescriptorSet.
const FILE: &str = "quadmpc.proto";

/// One field's type, as protobuf sees it.
pub trait Field {
    const TYPE: Type;
    const REPEATED: bool = false;
    /// A proto3 `optional` field (`None` is absent).
    const OPTIONAL: bool = false;
    fn put(&self, number: u32, out: &mut Vec<u8>);
    fn merge(&mut self, wire: WireType, r: &mut Reader) -> Result<(), DecodeError>;
}

/// A number that can stand alone or packed in a repeated field.
pub trait Scalar: Copy + Default {
    const TYPE: Type;
    const WIRE: WireType;
    fn put_value(self, out: &mut Vec<u8>);
    fn read_value(r: &mut Reader) -> Result<Self, DecodeError>;
}

impl Scalar for f64 {
    const TYPE: Type = Type::Double;
    const WIRE: WireType = WireType::SixtyFourBit;
    fn put_value(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_bits().to_le_bytes());
    }
    fn read_value(r: &mut Reader) -> Result<Self, DecodeError> {
        Ok(f64::from_bits(r.fixed64()?))
    }
}

impl Scalar for u64 {
    const TYPE: Type = Type::Uint64;
    const WIRE: WireType = WireType::Varint;
    fn put_value(self, out: &mut Vec<u8>) {
        put_varint(self, out);
    }
    fn read_value(r: &mut Reader) -> Result<Self, DecodeError> {
        r.varint()
    }
}

impl Scalar for u32 {
    const TYPE: Type = Type::Uint32;
    const WIRE: WireType = WireType::Varint;
    fn put_value(self, out: &mut Vec<u8>) {
        put_varint(u64::from(self), out);
    }
    fn read_value(r: &mut Reader) -> Result<Self, DecodeError> {
        // protobuf truncates a uint32 that came as a larger varint.
        Ok(r.varint()? as u32)
    }
}

impl Scalar for bool {
    const TYPE: Type = Type::Bool;
    const WIRE: WireType = WireType::Varint;
    fn put_value(self, out: &mut Vec<u8>) {
        put_varint(u64::from(self), out);
    }
    fn read_value(r: &mut Reader) -> Result<Self, DecodeError> {
        Ok(r.varint()? != 0)
    }
}

impl<S: Scalar> Field for S {
    const TYPE: Type = S::TYPE;
    fn put(&self, number: u32, out: &mut Vec<u8>) {
        put_key(number, S::WIRE, out);
        self.put_value(out);
    }
    fn merge(&mut self, wire: WireType, r: &mut Reader) -> Result<(), DecodeError> {
        wire::expect(wire, S::WIRE)?;
        *self = S::read_value(r)?;
        Ok(())
    }
}

impl Field for String {
    const TYPE: Type = Type::String;
    fn put(&self, number: u32, out: &mut Vec<u8>) {
        put_delimited(number, out, |b| b.extend_from_slice(self.as_bytes()));
    }
    fn merge(&mut self, wire: WireType, r: &mut Reader) -> Result<(), DecodeError> {
        wire::expect(wire, WireType::LengthDelimited)?;
        *self = String::from_utf8(r.delimited()?.to_vec())
            .map_err(|_| DecodeError("a string that is not UTF-8".into()))?;
        Ok(())
    }
}

/// A proto3 `optional` field: `None` is not written.
impl<S: Scalar> Field for Option<S> {
    const TYPE: Type = S::TYPE;
    const OPTIONAL: bool = true;
    fn put(&self, number: u32, out: &mut Vec<u8>) {
        if let Some(v) = self {
            v.put(number, out);
        }
    }
    fn merge(&mut self, wire: WireType, r: &mut Reader) -> Result<(), DecodeError> {
        self.get_or_insert_default().merge(wire, r)
    }
}

/// A fixed-size array: a packed repeated field (proto3's default) that
/// must hold exactly N values.
impl<S: Scalar, const N: usize> Field for [S; N] {
    const TYPE: Type = S::TYPE;
    const REPEATED: bool = true;
    fn put(&self, number: u32, out: &mut Vec<u8>) {
        put_delimited(number, out, |b| {
            for v in self {
                v.put_value(b);
            }
        });
    }
    fn merge(&mut self, wire: WireType, r: &mut Reader) -> Result<(), DecodeError> {
        wire::expect(wire, WireType::LengthDelimited)?;
        let mut inner = Reader::new(r.delimited()?);
        for (i, slot) in self.iter_mut().enumerate() {
            if inner.is_empty() {
                return Err(DecodeError(format!("{i} values where {N} were expected")));
            }
            *slot = S::read_value(&mut inner)?;
        }
        if !inner.is_empty() {
            return Err(DecodeError(format!("more than {N} values")));
        }
        Ok(())
    }
}

/// A message of ours, as protobuf.
pub trait Proto: Default {
    /// Its name in [`PACKAGE`].
    const NAME: &'static str;
    fn encode(&self) -> Vec<u8>;
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError>;
    fn descriptor() -> DescriptorProto;

    /// Full name, as a schema names it: `quadmpc.TrueState`.
    fn full_name() -> String {
        format!("{PACKAGE}.{}", Self::NAME)
    }
}

fn describe<F: Field>(_: &F, name: &str, number: u32) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number as i32),
        label: Some(if F::REPEATED {
            Label::Repeated
        } else {
            Label::Optional
        } as i32),
        r#type: Some(F::TYPE as i32),
        json_name: Some(name.to_string()),
        proto3_optional: F::OPTIONAL.then_some(true),
        ..Default::default()
    }
}

/// A message descriptor; each proto3 `optional` field gets the synthetic
/// one-field oneof protobuf expects of it.
fn message(name: &str, mut fields: Vec<FieldDescriptorProto>) -> DescriptorProto {
    let mut oneof_decl = Vec::new();
    for f in fields
        .iter_mut()
        .filter(|f| f.proto3_optional == Some(true))
    {
        f.oneof_index = Some(oneof_decl.len() as i32);
        oneof_decl.push(OneofDescriptorProto {
            name: Some(format!("_{}", f.name())),
            options: None,
        });
    }
    DescriptorProto {
        name: Some(name.to_string()),
        field: fields,
        oneof_decl,
        ..Default::default()
    }
}

/// Implements [`Proto`] for a message from its field list: `number name:
/// path.to.field;` (a path into nested structs gives a flat message).
macro_rules! proto {
    ($ty:ty => $name:literal { $($number:literal $field:ident: $($path:ident).+;)* }) => {
        impl Proto for $ty {
            const NAME: &'static str = $name;

            fn encode(&self) -> Vec<u8> {
                let mut out = Vec::with_capacity(256);
                $( Field::put(&self.$($path).+, $number, &mut out); )*
                out
            }

            fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
                let mut m = Self::default();
                let mut r = Reader::new(bytes);
                while let Some((number, wire)) = r.key()? {
                    match number {
                        $( $number => Field::merge(&mut m.$($path).+, wire, &mut r)?, )*
                        _ => r.skip(wire)?,
                    }
                }
                Ok(m)
            }

            fn descriptor() -> DescriptorProto {
                let m = Self::default();
                message($name, vec![$( describe(&m.$($path).+, stringify!($field), $number) ),*])
            }
        }
    };
}

proto!(Tick => "Tick" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 last: last;
});

proto!(Setpoint => "Setpoint" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 position: position;
    6 velocity: velocity;
    7 acceleration: acceleration;
    8 yaw: yaw;
    9 attitude: attitude;
    10 attitude_only: attitude_only;
});

proto!(AttitudeCommand => "AttitudeCommand" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 thrust: thrust;
    6 roll: roll;
    7 pitch: pitch;
    8 yaw: yaw;
});

proto!(ActuatorCommand => "ActuatorCommand" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 controller_id: controller_id;
    6 controller_kind: controller_kind;
    7 u: u;
    8 status: status;
    9 iterations: iterations;
});

proto!(TrueState => "TrueState" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 position: state.position;
    6 velocity: state.velocity;
    7 attitude: state.attitude;
    8 euler_rates: state.euler_rates;
    9 body_rates: state.body_rates;
    10 rotor_rpm: state.rotor_rpm;
    11 applied: applied;
    12 active_controller: active_controller;
    13 fallback: fallback;
    14 missed_ticks: missed_ticks;
    15 attitude_min: attitude_trace.min;
    16 attitude_max: attitude_trace.max;
    17 attitude_mean: attitude_trace.mean;
    18 attitude_mean_sq: attitude_trace.mean_sq;
    19 trace_samples: attitude_trace.samples;
    20 trace_step_s: attitude_trace.step_s;
});

proto!(SensorReading => "SensorReading" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 attitude: attitude;
    6 body_rates: body_rates;
    7 position: position;
    8 applied: applied;
});

proto!(StateEstimate => "StateEstimate" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 position: position;
    6 velocity: velocity;
    7 attitude: attitude;
    8 euler_rates: euler_rates;
    9 angular_accel_disturbance: angular_accel_disturbance;
    10 accel_disturbance: accel_disturbance;
    11 applied: applied;
});

proto!(ParameterEstimate => "ParameterEstimate" {
    1 tick: stamp.tick;
    2 sim_time_s: stamp.sim_time_s;
    3 compute_ns: stamp.compute_ns;
    4 pid: stamp.pid;
    5 mass_kg: mass_kg;
    6 inertia_kg_m2: inertia_kg_m2;
    7 relative_sigma: relative_sigma;
    8 updates: updates;
});

proto!(ServiceStatus => "ServiceStatus" {
    1 service: service;
    2 state: state;
    3 pid: pid;
    4 controller_id: controller_id;
    5 tick: tick;
    6 detail: detail;
});

proto!(ControlMessage => "ControlMessage" {
    1 seq: seq;
    2 command: command;
    3 at_tick: at_tick;
});

proto!(Handover => "Handover" {
    1 seq: seq;
    2 to_controller: to_controller;
    3 on_time_ticks: on_time_ticks;
});

proto!(SwapRequest => "SwapRequest" {
    1 seq: seq;
    2 controller_kind: controller_kind;
    3 requester: requester;
});

proto!(SwapReply => "SwapReply" {
    1 seq: seq;
    2 requester: requester;
    3 verdict: verdict;
});

proto!(EventRecord => "Event" {
    1 flight: flight;
    2 at_s: at_s;
    3 kind: kind;
    4 from: from;
    5 to: to;
    6 missed_ticks: missed_ticks;
    7 recovered: recovered;
    8 handover_ms: handover_ms;
    9 detail: detail;
    10 until_s: until_s;
    11 ticks: ticks;
});

/// The FileDescriptorSet of every message above (one file, `quadmpc.proto`):
/// the schema data of each of our channels.
pub fn file_descriptor_set() -> Vec<u8> {
    let file = FileDescriptorProto {
        name: Some(FILE.to_string()),
        package: Some(PACKAGE.to_string()),
        syntax: Some("proto3".to_string()),
        message_type: vec![
            Tick::descriptor(),
            Setpoint::descriptor(),
            AttitudeCommand::descriptor(),
            ActuatorCommand::descriptor(),
            TrueState::descriptor(),
            SensorReading::descriptor(),
            StateEstimate::descriptor(),
            ParameterEstimate::descriptor(),
            ServiceStatus::descriptor(),
            ControlMessage::descriptor(),
            Handover::descriptor(),
            SwapRequest::descriptor(),
            SwapReply::descriptor(),
            EventRecord::descriptor(),
        ],
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// A message's channel in a recording: the name of the iceoryx2 topic it
/// travels on (`quadmpc/true-state`); the launcher's event records have
/// one of their own.
pub trait Recorded: Proto {
    const TOPIC: &'static str;
}

macro_rules! recorded {
    ($($ty:ty => $topic:expr;)*) => {
        $(impl Recorded for $ty {
            const TOPIC: &'static str = $topic;
        })*

        /// Every channel of our messages: its topic and the schema's name.
        pub fn channels() -> Vec<(&'static str, String)> {
            vec![$((<$ty>::TOPIC, <$ty>::full_name())),*]
        }
    };
}

/// Channel of the flight's event records (swaps, kills, fallback episodes…).
pub const EVENTS: &str = "quadmpc/events";

recorded! {
    Tick => services::TICK.name;
    Setpoint => services::SETPOINT.name;
    AttitudeCommand => services::ATTITUDE_COMMAND.name;
    ActuatorCommand => services::ACTUATOR_COMMAND.name;
    TrueState => services::TRUE_STATE.name;
    SensorReading => services::SENSOR.name;
    StateEstimate => services::ESTIMATE.name;
    ParameterEstimate => services::PARAMETERS.name;
    ServiceStatus => services::STATUS.name;
    ControlMessage => services::CONTROL.name;
    Handover => services::HANDOVER.name;
    SwapRequest => services::SWAP_REQUEST.name;
    SwapReply => services::SWAP_REPLY.name;
    EventRecord => EVENTS;
}
