//! A flight's recording: every message of every recorded topic, one MCAP
//! file per flight (`recordings/<flight>.mcap`), our messages as protobuf
//! with their schema, plus Foxglove's schemas for a 3D view. The format,
//! its channels and how to open it elsewhere: docs/recordings.md.

pub mod reader;
pub mod schema;
mod wire;
pub mod writer;

#[cfg(test)]
mod tests;

pub use reader::Recording;
pub use schema::{Proto, Recorded};
pub use writer::{FlightRecording, Sink};
