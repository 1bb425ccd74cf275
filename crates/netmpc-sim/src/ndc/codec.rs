//! Packets of the MPC-NDC scheme (docs/theory.md §9, "MPC-NDC baseline"): the sensor's measurement and the
//! controller's whole input sequence, one datagram each.
//!
//! Layout (little endian), version 1:
//!
//! | bytes | field |
//! |---|---|
//! | 0 | magic `0xDC` |
//! | 1 | version `1` |
//! | 2 | kind: `1` measurement, `2` sequence |
//! | 3 | width: scalars per element (`n` for a measurement, `m` for a sequence) |
//! | 4..6 | count: elements (`1` for a measurement, `Nc` for a sequence), u16 |
//! | 6..10 | stamp, u32 (sample index mod 2^32): measurement time, or for a sequence the time `t_start` its element 0 is meant to act |
//! | 10.. | `width * count` scalars, f32 |
//!
//! The header is [`HEADER_BYTES`] = 6 bytes; the *payload* is the stamp plus the scalars
//! (for `Nc = 33`, `m = 2`: 32 + 66 * 32 = 2144 bits). Decoding never panics: every
//! malformed datagram is a [`DecodeError`] value, which the roles count by
//! [`DecodeError::reason`].

/// First byte of every NDC packet.
pub const MAGIC: u8 = 0xDC;
/// Codec version.
pub const VERSION: u8 = 1;
/// Header length in bytes (magic, version, kind, width, count).
pub const HEADER_BYTES: usize = 6;
/// Stamp length in bytes.
pub const STAMP_BYTES: usize = 4;
/// Bytes per scalar (f32).
pub const SCALAR_BYTES: usize = 4;

/// Packet kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Measurement = 1,
    Sequence = 2,
}

/// Why a datagram was rejected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("datagram of {0} bytes is shorter than the header and stamp")]
    Truncated(usize),
    #[error("bad magic byte {0:#04x}")]
    BadMagic(u8),
    #[error("unsupported codec version {0}")]
    BadVersion(u8),
    #[error("unexpected packet kind {0}")]
    BadKind(u8),
    #[error("packet shape {width}x{count}, expected {exp_width}x{exp_count}")]
    Shape {
        width: usize,
        count: usize,
        exp_width: usize,
        exp_count: usize,
    },
    #[error("datagram has {got} bytes, header announces {expected}")]
    Length { expected: usize, got: usize },
    #[error("scalar {0} is not finite")]
    NonFinite(usize),
}

impl DecodeError {
    /// Stable short reason, for rejection counters.
    pub fn reason(&self) -> &'static str {
        match self {
            Self::Truncated(_) => "truncated",
            Self::BadMagic(_) => "bad_magic",
            Self::BadVersion(_) => "bad_version",
            Self::BadKind(_) => "bad_kind",
            Self::Shape { .. } => "bad_shape",
            Self::Length { .. } => "bad_length",
            Self::NonFinite(_) => "non_finite",
        }
    }
}

/// Total datagram bytes for `width * count` scalars.
pub const fn datagram_bytes(width: usize, count: usize) -> usize {
    HEADER_BYTES + STAMP_BYTES + SCALAR_BYTES * width * count
}

/// Payload bits (stamp + scalars, no header) for `width * count` scalars.
pub const fn payload_bits(width: usize, count: usize) -> usize {
    8 * (STAMP_BYTES + SCALAR_BYTES * width * count)
}

fn encode(kind: Kind, stamp: u32, width: usize, values: &[f64], out: &mut Vec<u8>) {
    debug_assert!(width > 0 && width <= 255 && values.len().is_multiple_of(width));
    let count = values.len() / width;
    debug_assert!(count <= u16::MAX as usize);
    out.clear();
    out.reserve(datagram_bytes(width, count));
    out.push(MAGIC);
    out.push(VERSION);
    out.push(kind as u8);
    out.push(width as u8);
    out.extend_from_slice(&(count as u16).to_le_bytes());
    out.extend_from_slice(&stamp.to_le_bytes());
    for v in values {
        out.extend_from_slice(&(*v as f32).to_le_bytes());
    }
}

/// Encode a measurement `x` taken at `stamp`.
pub fn encode_measurement(stamp: u32, x: &[f64], out: &mut Vec<u8>) {
    encode(Kind::Measurement, stamp, x.len(), x, out)
}

/// Encode a sequence of `u.len() / m` elements of width `m`, element 0 meant to act at
/// `t_start`.
pub fn encode_sequence(t_start: u32, m: usize, u: &[f64], out: &mut Vec<u8>) {
    encode(Kind::Sequence, t_start, m, u, out)
}

/// Decode a datagram of the given kind and shape into `values`
/// (`values.len() == width * count`); returns the stamp.
pub fn decode(
    bytes: &[u8],
    kind: Kind,
    width: usize,
    count: usize,
    values: &mut [f64],
) -> Result<u32, DecodeError> {
    if bytes.len() < HEADER_BYTES + STAMP_BYTES {
        return Err(DecodeError::Truncated(bytes.len()));
    }
    if bytes[0] != MAGIC {
        return Err(DecodeError::BadMagic(bytes[0]));
    }
    if bytes[1] != VERSION {
        return Err(DecodeError::BadVersion(bytes[1]));
    }
    if bytes[2] != kind as u8 {
        return Err(DecodeError::BadKind(bytes[2]));
    }
    let w = bytes[3] as usize;
    let c = u16::from_le_bytes([bytes[4], bytes[5]]) as usize;
    if w != width || c != count || values.len() != width * count {
        return Err(DecodeError::Shape {
            width: w,
            count: c,
            exp_width: width,
            exp_count: count,
        });
    }
    let expected = datagram_bytes(w, c);
    if bytes.len() != expected {
        return Err(DecodeError::Length {
            expected,
            got: bytes.len(),
        });
    }
    let stamp = u32::from_le_bytes([bytes[6], bytes[7], bytes[8], bytes[9]]);
    let body = &bytes[HEADER_BYTES + STAMP_BYTES..];
    for (i, (chunk, v)) in body
        .chunks_exact(SCALAR_BYTES)
        .zip(values.iter_mut())
        .enumerate()
    {
        let f = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        if !f.is_finite() {
            return Err(DecodeError::NonFinite(i));
        }
        *v = f as f64;
    }
    Ok(stamp)
}

/// Recover a full tick from a 32-bit stamp, taking the tick nearest to `now`
/// (differences within +-2^31 samples).
pub fn unwrap_stamp(now: u64, stamp: u32) -> u64 {
    let diff = stamp.wrapping_sub(now as u32) as i32 as i64;
    (now as i64 + diff).max(0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn sequence_round_trip(stamp in any::<u32>(), m in 1usize..4, nc in 1usize..40, seed in any::<u64>()) {
            let u: Vec<f64> = (0..m * nc).map(|i| ((i as f64 + 1.0) * (seed % 1000) as f64 * 0.37).sin() * 0.5).collect();
            let mut buf = Vec::new();
            encode_sequence(stamp, m, &u, &mut buf);
            prop_assert_eq!(buf.len(), datagram_bytes(m, nc));
            let mut back = vec![0.0; m * nc];
            let s = decode(&buf, Kind::Sequence, m, nc, &mut back).unwrap();
            prop_assert_eq!(s, stamp);
            for (a, b) in u.iter().zip(&back) {
                prop_assert_eq!(*b, *a as f32 as f64);
            }
        }

        /// Arbitrary bytes never panic the decoder; anything accepted is well formed.
        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let mut out = vec![0.0; 10];
            if decode(&bytes, Kind::Measurement, 5, 2, &mut out).is_ok() {
                prop_assert_eq!(bytes.len(), datagram_bytes(5, 2));
                prop_assert!(out.iter().all(|v| v.is_finite()));
            }
        }

        /// Any single-byte corruption of the header is detected (or decodes identically).
        #[test]
        fn header_corruption_is_detected(pos in 0usize..6, val in any::<u8>()) {
            let mut buf = Vec::new();
            encode_measurement(7, &[1.0, 2.0, 3.0], &mut buf);
            let orig = buf[pos];
            buf[pos] = val;
            let mut out = vec![0.0; 3];
            let r = decode(&buf, Kind::Measurement, 3, 1, &mut out);
            prop_assert_eq!(r.is_ok(), val == orig);
        }

        #[test]
        fn stamp_unwrap_round_trip(now in 0u64..(1u64 << 40), back in -1000i64..1000) {
            let t = (now as i64 + back).max(0) as u64;
            prop_assert_eq!(unwrap_stamp(now, t as u32), t);
        }
    }

    #[test]
    fn specific_errors() {
        let mut buf = Vec::new();
        encode_measurement(3, &[1.0, f64::INFINITY], &mut buf);
        let mut out = [0.0; 2];
        assert_eq!(
            decode(&buf, Kind::Measurement, 2, 1, &mut out),
            Err(DecodeError::NonFinite(1))
        );
        encode_measurement(3, &[1.0, 2.0], &mut buf);
        assert_eq!(
            decode(&buf[..5], Kind::Measurement, 2, 1, &mut out)
                .unwrap_err()
                .reason(),
            "truncated"
        );
        assert_eq!(
            decode(&buf, Kind::Sequence, 2, 1, &mut out)
                .unwrap_err()
                .reason(),
            "bad_kind"
        );
        buf.push(0);
        assert_eq!(
            decode(&buf, Kind::Measurement, 2, 1, &mut out)
                .unwrap_err()
                .reason(),
            "bad_length"
        );
        assert_eq!(payload_bits(2, 33), 2144);
    }
}
