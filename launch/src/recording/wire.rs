//! The protobuf wire format, as far as our messages use it: varints,
//! 64-bit little-endian numbers and length-delimited fields
//! (<https://protobuf.dev/programming-guides/encoding/>). prost's own
//! primitives are internal to its derive, so they are written here; the
//! tests check them against the descriptor, and a reader written elsewhere
//! (Python's protobuf, tests/external) decodes them.

use std::fmt;

/// How a field's value is laid out on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireType {
    Varint = 0,
    SixtyFourBit = 1,
    LengthDelimited = 2,
    ThirtyTwoBit = 5,
}

/// A recorded message that does not decode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError(pub String);

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "not a valid protobuf message: {}", self.0)
    }
}

impl std::error::Error for DecodeError {}

fn error<T>(what: impl Into<String>) -> Result<T, DecodeError> {
    Err(DecodeError(what.into()))
}

pub fn put_varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

pub fn put_key(number: u32, wire: WireType, out: &mut Vec<u8>) {
    put_varint((u64::from(number) << 3) | wire as u64, out);
}

/// A length-delimited field: its key, its length, then what `body` writes.
pub fn put_delimited(number: u32, out: &mut Vec<u8>, body: impl FnOnce(&mut Vec<u8>)) {
    let mut inner = Vec::new();
    body(&mut inner);
    put_key(number, WireType::LengthDelimited, out);
    put_varint(inner.len() as u64, out);
    out.extend_from_slice(&inner);
}

/// Reads one message's fields in order.
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { rest: bytes }
    }

    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if self.rest.len() < n {
            return error(format!("{n} bytes wanted, {} left", self.rest.len()));
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }

    pub fn varint(&mut self) -> Result<u64, DecodeError> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.take(1)?[0];
            v |= u64::from(b & 0x7f) << shift;
            if b < 0x80 {
                return Ok(v);
            }
        }
        error("a varint longer than 10 bytes")
    }

    pub fn fixed64(&mut self) -> Result<u64, DecodeError> {
        let bytes = self.take(8)?;
        Ok(u64::from_le_bytes(bytes.try_into().expect("8 bytes")))
    }

    pub fn delimited(&mut self) -> Result<&'a [u8], DecodeError> {
        let n = self.varint()?;
        self.take(usize::try_from(n).map_err(|_| DecodeError(format!("length {n}")))?)
    }

    /// The next field's number and wire type; `None` at the end.
    pub fn key(&mut self) -> Result<Option<(u32, WireType)>, DecodeError> {
        if self.rest.is_empty() {
            return Ok(None);
        }
        let key = self.varint()?;
        let wire = match key & 7 {
            0 => WireType::Varint,
            1 => WireType::SixtyFourBit,
            2 => WireType::LengthDelimited,
            5 => WireType::ThirtyTwoBit,
            w => return error(format!("wire type {w}")),
        };
        let number = u32::try_from(key >> 3).map_err(|_| DecodeError("field number".into()))?;
        Ok(Some((number, wire)))
    }

    /// Skips a field this reader does not know (a newer writer's).
    pub fn skip(&mut self, wire: WireType) -> Result<(), DecodeError> {
        match wire {
            WireType::Varint => self.varint().map(drop),
            WireType::SixtyFourBit => self.take(8).map(drop),
            WireType::LengthDelimited => self.delimited().map(drop),
            WireType::ThirtyTwoBit => self.take(4).map(drop),
        }
    }
}

/// Fails unless a field came as `expected`.
pub fn expect(got: WireType, expected: WireType) -> Result<(), DecodeError> {
    if got == expected {
        Ok(())
    } else {
        error(format!("wire type {got:?} where {expected:?} was expected"))
    }
}
