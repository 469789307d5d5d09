//! The wire envelope: a little-endian `u16` protocol version followed by the postcard encoding
//! of one message, nothing after it.

use serde::{de::DeserializeOwned, Serialize};
use thiserror::Error;

/// The protocol version this build speaks. Bump it on any change of a message layout.
pub const PROTOCOL_VERSION: u16 = 12;

/// Messages longer than this are refused before decoding (the largest real message is a few
/// hundred bytes).
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// Why a payload was refused. Every variant is a counted, logged bad message, never a panic.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum DecodeError {
    /// Fewer than the two bytes of the version header.
    #[error("message of {0} bytes has no version header")]
    MissingHeader(usize),
    /// The peer speaks another protocol version.
    #[error("protocol version {got}, this build speaks {PROTOCOL_VERSION}")]
    WrongVersion {
        /// The version found in the header.
        got: u16,
    },
    /// The payload is larger than [`MAX_MESSAGE_BYTES`].
    #[error("message of {0} bytes exceeds the {MAX_MESSAGE_BYTES}-byte limit")]
    Oversized(usize),
    /// The body ended before the message was complete.
    #[error("truncated message")]
    Truncated,
    /// Bytes were left after a complete message.
    #[error("{0} trailing bytes after the message")]
    TrailingBytes(usize),
    /// The body is not a valid encoding of the expected message.
    #[error("malformed message: {0}")]
    Malformed(String),
}

/// Encodes `msg` with the version header.
pub fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    let out = PROTOCOL_VERSION.to_le_bytes().to_vec();
    // Serializing our own structs into a Vec cannot fail (no maps with non-string keys, no
    // sequences of unknown length).
    match postcard::to_extend(msg, out) {
        Ok(v) => v,
        Err(e) => unreachable!("postcard failed to encode a protocol message: {e}"),
    }
}

/// Decodes one message, refusing a wrong version, truncated data, oversized and trailing bytes.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, DecodeError> {
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(DecodeError::Oversized(bytes.len()));
    }
    if bytes.len() < 2 {
        return Err(DecodeError::MissingHeader(bytes.len()));
    }
    let got = u16::from_le_bytes([bytes[0], bytes[1]]);
    if got != PROTOCOL_VERSION {
        return Err(DecodeError::WrongVersion { got });
    }
    match postcard::take_from_bytes::<T>(&bytes[2..]) {
        Ok((msg, [])) => Ok(msg),
        Ok((_, rest)) => Err(DecodeError::TrailingBytes(rest.len())),
        Err(postcard::Error::DeserializeUnexpectedEnd) => Err(DecodeError::Truncated),
        Err(e) => Err(DecodeError::Malformed(e.to_string())),
    }
}
