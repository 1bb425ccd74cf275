//! Packets of the NCS-MPC-Algorithm and their compact, versioned binary codec.
//!
//! Two packet types travel the network (paper Section 4, "time-stamp mechanism"):
//! - [`Measurement`] `(x_p, t_x)`: sensor to controller (SENSOR SIDE 1.1);
//! - [`Command`] `(u, t_u)`: controller to actuator (CONTROLLER SIDE 1.3).
//!
//! # Wire format (version 1)
//!
//! ```text
//! +--------+------+-------+-----+----------+-----------+ +-------+----------------+ +-----+
//! | 0xA1   | kind | flags | dim | [key id] | [seq u32] | | stamp | dim values     | | tag |
//! +--------+------+-------+-----+----------+-----------+ +-------+----------------+ +-----+
//!  \__________________ header (4..=9 bytes) __________/   \____ payload _________/   tag
//! ```
//!
//! - byte 0: magic (high nibble `0xA`) and version (low nibble, currently 1);
//! - byte 1: kind, `1` = measurement, `2` = command;
//! - byte 2: flags: bits 0-1 scalar width (`0` = f32, `1` = f64), bit 2 key id present,
//!   bit 3 sequence present, bits 4-7 tag length in units of 4 bytes;
//! - byte 3: dimension (`n` or `m`, 1..=255);
//! - optional key id (1 byte), optional sequence (u32 little endian);
//! - payload: stamp (u32 little endian) then `dim` values (f32 or f64 little endian);
//! - tag: [`crate::auth::Authenticator::tag_len`] bytes over everything before it.
//!
//! For `m = 2`, f32 values and the 32-bit stamp, the command payload is exactly
//! `32 + 2*32 = 96` bits, as in the paper; header and tag are counted separately
//! ([`Header::payload_bits`], [`Header::header_bytes`], [`Header::tag_bytes`]).
//!
//! Decoding never panics. It rejects, with a precise [`DecodeError`]: short buffers, a
//! bad magic or version, unknown or unexpected kinds, reserved flag bits, a tag length
//! that differs from the authenticator's, a dimension other than the expected one,
//! trailing bytes, a bad tag (checked before any value is read) and non-finite values.
//!
//! # Stamps
//!
//! Stamps are sample indices modulo `2^32` and are compared with serial-number
//! arithmetic ([`stamp_newer`], [`stamp_age`]): `a` is newer than `b` when
//! `a - b (mod 2^32)` lies in `1..2^31`. At 100 Hz this wraps after 497 days and the
//! comparisons stay correct across the wrap as long as the stamps compared are less than
//! `2^31` samples apart.
use crate::auth::{tag_len_supported, Authenticator};
use num_traits::Float;

/// Magic high nibble of byte 0.
pub const MAGIC: u8 = 0xA0;
/// Codec version (low nibble of byte 0).
pub const VERSION: u8 = 1;
/// Fixed part of the header: magic/version, kind, flags, dimension.
pub const BASE_HEADER_LEN: usize = 4;
/// Largest header: fixed part, key id and sequence.
pub const MAX_HEADER_LEN: usize = BASE_HEADER_LEN + 1 + 4;
/// Bytes of the stamp in the payload.
pub const STAMP_LEN: usize = 4;

const FLAG_WIDTH_MASK: u8 = 0b0000_0011;
const FLAG_KEY_ID: u8 = 0b0000_0100;
const FLAG_SEQ: u8 = 0b0000_1000;
const FLAG_TAG_SHIFT: u8 = 4;

/// Which packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// Sensor to controller, `(x_p, t_x)`.
    Measurement = 1,
    /// Controller to actuator, `(u, t_u)`.
    Command = 2,
}

impl Kind {
    fn from_byte(b: u8) -> Option<Kind> {
        match b {
            1 => Some(Kind::Measurement),
            2 => Some(Kind::Command),
            _ => None,
        }
    }
}

/// Width of every value on the wire.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ScalarWidth {
    /// IEEE 754 binary32 (the paper's "32 bit to encode a scalar").
    #[default]
    F32,
    /// IEEE 754 binary64.
    F64,
}

impl ScalarWidth {
    /// Bytes per value.
    pub const fn bytes(self) -> usize {
        match self {
            ScalarWidth::F32 => 4,
            ScalarWidth::F64 => 8,
        }
    }
    const fn code(self) -> u8 {
        match self {
            ScalarWidth::F32 => 0,
            ScalarWidth::F64 => 1,
        }
    }
}

/// The parsed (or to-be-written) packet header. It fully determines the packet length.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Header {
    /// Codec version (1).
    pub version: u8,
    pub kind: Kind,
    pub width: ScalarWidth,
    /// Number of values in the payload (`n` for a measurement, `m` for a command).
    pub dim: u8,
    /// Optional key identifier (for key rotation by the authenticator's owner).
    pub key_id: Option<u8>,
    /// Optional sequence number. The controller puts its issue time here so that the
    /// actuator can order two commands computed from the same measurement (see
    /// [`crate::actuator`]); replay protection in `netmpc-net` may use it too.
    pub seq: Option<u32>,
    /// Tag length in bytes (a multiple of 4, at most [`crate::auth::MAX_TAG_LEN`]).
    pub tag_len: u8,
}

impl Header {
    /// Header bytes (4 to 9).
    pub const fn header_bytes(&self) -> usize {
        BASE_HEADER_LEN
            + if self.key_id.is_some() { 1 } else { 0 }
            + if self.seq.is_some() { 4 } else { 0 }
    }
    /// Payload bytes: stamp plus `dim` values.
    pub const fn payload_bytes(&self) -> usize {
        STAMP_LEN + self.dim as usize * self.width.bytes()
    }
    /// Payload bits (96 for a 2-input f32 command, as in the paper).
    pub const fn payload_bits(&self) -> usize {
        8 * self.payload_bytes()
    }
    /// Authentication tag bytes.
    pub const fn tag_bytes(&self) -> usize {
        self.tag_len as usize
    }
    /// Whole packet bytes: header + payload + tag.
    pub const fn packet_bytes(&self) -> usize {
        self.header_bytes() + self.payload_bytes() + self.tag_bytes()
    }

    /// Parse only the header at the start of `buf` (no length, tag or value check).
    pub fn parse(buf: &[u8]) -> Result<Header, DecodeError> {
        if buf.len() < BASE_HEADER_LEN {
            return Err(DecodeError::TooShort);
        }
        let b0 = buf[0];
        if b0 & 0xF0 != MAGIC {
            return Err(DecodeError::BadMagic);
        }
        let version = b0 & 0x0F;
        if version != VERSION {
            return Err(DecodeError::UnsupportedVersion);
        }
        let kind = Kind::from_byte(buf[1]).ok_or(DecodeError::UnknownKind)?;
        let flags = buf[2];
        let width = match flags & FLAG_WIDTH_MASK {
            0 => ScalarWidth::F32,
            1 => ScalarWidth::F64,
            _ => return Err(DecodeError::UnsupportedScalar),
        };
        let tag_len = (flags >> FLAG_TAG_SHIFT) * 4;
        let dim = buf[3];
        if dim == 0 {
            return Err(DecodeError::DimensionMismatch);
        }
        let mut at = BASE_HEADER_LEN;
        let key_id = if flags & FLAG_KEY_ID != 0 {
            let k = *buf.get(at).ok_or(DecodeError::TooShort)?;
            at += 1;
            Some(k)
        } else {
            None
        };
        let seq = if flags & FLAG_SEQ != 0 {
            let s = read_u32(buf, at).ok_or(DecodeError::TooShort)?;
            Some(s)
        } else {
            None
        };
        Ok(Header {
            version,
            kind,
            width,
            dim,
            key_id,
            seq,
            tag_len,
        })
    }

    /// Write the header into the start of `out`; returns the bytes written.
    fn write(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let len = self.header_bytes();
        if out.len() < len {
            return Err(EncodeError::BufferTooSmall);
        }
        let mut flags = self.width.code() | ((self.tag_len / 4) << FLAG_TAG_SHIFT);
        if self.key_id.is_some() {
            flags |= FLAG_KEY_ID;
        }
        if self.seq.is_some() {
            flags |= FLAG_SEQ;
        }
        out[0] = MAGIC | (self.version & 0x0F);
        out[1] = self.kind as u8;
        out[2] = flags;
        out[3] = self.dim;
        let mut at = BASE_HEADER_LEN;
        if let Some(k) = self.key_id {
            out[at] = k;
            at += 1;
        }
        if let Some(s) = self.seq {
            out[at..at + 4].copy_from_slice(&s.to_le_bytes());
        }
        Ok(len)
    }
}

/// How to encode: wire width and optional header fields. Default: f32, no key id, no
/// sequence (the paper's 96-bit command payload).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EncodeOptions {
    pub width: ScalarWidth,
    pub key_id: Option<u8>,
    pub seq: Option<u32>,
}

impl EncodeOptions {
    pub fn width(mut self, w: ScalarWidth) -> Self {
        self.width = w;
        self
    }
    pub fn key_id(mut self, k: Option<u8>) -> Self {
        self.key_id = k;
        self
    }
    pub fn seq(mut self, s: Option<u32>) -> Self {
        self.seq = s;
        self
    }
    /// The header these options give for a packet of `kind` with `dim` values.
    pub fn header(&self, kind: Kind, dim: u8, tag_len: u8) -> Header {
        Header {
            version: VERSION,
            kind,
            width: self.width,
            dim,
            key_id: self.key_id,
            seq: self.seq,
            tag_len,
        }
    }
}

/// Why a value could not be built (dimension, finiteness).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PacketError {
    /// Zero values, more than the capacity, or more than 255.
    DimensionOutOfRange,
    /// A NaN or infinity.
    NonFinite,
}

/// A state measurement `(x_p, t_x)` (SENSOR SIDE 1.1), capacity `NX`, `n` values used.
///
/// `applied` is the *applied-input report* of delay compensation (`docs/theory.md` §8,
/// "Delay compensation"): the issue time (header sequence) of the command the actuator
/// applied in the sample before `t_x`, i.e. the last input that acted on `x(t_x)`.
/// On the wire it travels in the header's sequence field (32 bits, sensor to
/// controller); `None` when the actuator applied no command yet or the sensor does not
/// report it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement<T, const NX: usize> {
    /// Sample index at which the state was measured (`t_x`).
    pub stamp: u32,
    /// Issue time of the command applied just before `t_x` (see above).
    pub applied: Option<u32>,
    x: [T; NX],
    n: usize,
}

impl<T: Float, const NX: usize> Measurement<T, NX> {
    /// Build from the first `x.len()` states; `1 <= x.len() <= min(NX, 255)`, all finite.
    pub fn new(stamp: u32, x: &[T]) -> Result<Self, PacketError> {
        let buf = fill::<T, NX>(x)?;
        Ok(Measurement {
            stamp,
            applied: None,
            x: buf,
            n: x.len(),
        })
    }
    /// The same measurement with the applied-input report `applied`.
    pub fn with_applied(mut self, applied: Option<u32>) -> Self {
        self.applied = applied;
        self
    }
    /// The state (length `n`).
    pub fn x(&self) -> &[T] {
        &self.x[..self.n]
    }
    /// `n`.
    pub fn dim(&self) -> usize {
        self.n
    }
}

/// A command `(u, t_u)` (CONTROLLER SIDE 1.3), capacity `NU`, `m` values used.
///
/// `stamp` is the stamp of the measurement the command was computed from (see
/// [`crate::controller`], "stamps").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command<T, const NU: usize> {
    /// `t_u`.
    pub stamp: u32,
    u: [T; NU],
    m: usize,
}

impl<T: Float, const NU: usize> Command<T, NU> {
    /// Build from `u`; `1 <= u.len() <= min(NU, 255)`, all finite.
    pub fn new(stamp: u32, u: &[T]) -> Result<Self, PacketError> {
        let buf = fill::<T, NU>(u)?;
        Ok(Command {
            stamp,
            u: buf,
            m: u.len(),
        })
    }
    /// The input (length `m`).
    pub fn u(&self) -> &[T] {
        &self.u[..self.m]
    }
    /// `m`.
    pub fn dim(&self) -> usize {
        self.m
    }
}

fn fill<T: Float, const N: usize>(v: &[T]) -> Result<[T; N], PacketError> {
    if v.is_empty() || v.len() > N || v.len() > 255 {
        return Err(PacketError::DimensionOutOfRange);
    }
    if v.iter().any(|a| !a.is_finite()) {
        return Err(PacketError::NonFinite);
    }
    let mut buf = [T::zero(); N];
    buf[..v.len()].copy_from_slice(v);
    Ok(buf)
}

/// A decoded packet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Packet<T, const NX: usize, const NU: usize> {
    Measurement(Measurement<T, NX>),
    Command(Command<T, NU>),
}

/// Why encoding failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// `out` is shorter than the packet (see [`Header::packet_bytes`]).
    BufferTooSmall,
    /// A value is not finite in the wire width (e.g. an f64 beyond the f32 range).
    NonFinite,
    /// The authenticator's tag length is not a multiple of 4 or exceeds 60 bytes.
    UnsupportedTagLength,
}

/// Why a buffer was rejected. Every variant is a counted rejection, never a panic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DecodeError {
    /// Fewer bytes than the header announces.
    TooShort,
    /// Byte 0 does not carry the magic nibble `0xA`.
    BadMagic,
    /// Version nibble other than [`VERSION`].
    UnsupportedVersion,
    /// Kind byte is neither measurement nor command.
    UnknownKind,
    /// A valid kind, but not the one expected here.
    WrongKind,
    /// Scalar-width code other than f32/f64, or a width the receiver does not accept.
    UnsupportedScalar,
    /// Header tag length differs from the receiver's authenticator.
    TagLengthMismatch,
    /// Dimension byte is zero or differs from the expected `n`/`m`.
    DimensionMismatch,
    /// More bytes than the header announces.
    TrailingBytes,
    /// The authentication tag does not verify.
    BadTag,
    /// A NaN or infinity (or a value out of range of the receiver's scalar type).
    NonFinite,
}

impl DecodeError {
    /// Every reason, in declaration order (for per-reason counters).
    pub const ALL: [DecodeError; 11] = [
        DecodeError::TooShort,
        DecodeError::BadMagic,
        DecodeError::UnsupportedVersion,
        DecodeError::UnknownKind,
        DecodeError::WrongKind,
        DecodeError::UnsupportedScalar,
        DecodeError::TagLengthMismatch,
        DecodeError::DimensionMismatch,
        DecodeError::TrailingBytes,
        DecodeError::BadTag,
        DecodeError::NonFinite,
    ];
    /// Position in [`DecodeError::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
    /// A stable snake_case label, e.g. `"bad_tag"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            DecodeError::TooShort => "too_short",
            DecodeError::BadMagic => "bad_magic",
            DecodeError::UnsupportedVersion => "unsupported_version",
            DecodeError::UnknownKind => "unknown_kind",
            DecodeError::WrongKind => "wrong_kind",
            DecodeError::UnsupportedScalar => "unsupported_scalar",
            DecodeError::TagLengthMismatch => "tag_length_mismatch",
            DecodeError::DimensionMismatch => "dimension_mismatch",
            DecodeError::TrailingBytes => "trailing_bytes",
            DecodeError::BadTag => "bad_tag",
            DecodeError::NonFinite => "non_finite",
        }
    }
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DecodeError {}

/// What the receiver accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Expect {
    /// State dimension of measurements.
    pub n: usize,
    /// Input dimension of commands.
    pub m: usize,
    /// Accept only this kind (`None`: both).
    pub kind: Option<Kind>,
    /// Accept only this wire width (`None`: both, converted to `T`).
    pub width: Option<ScalarWidth>,
}

impl Expect {
    /// Measurements of dimension `n` only (the controller's input).
    pub fn measurement(n: usize) -> Self {
        Expect {
            n,
            m: 0,
            kind: Some(Kind::Measurement),
            width: None,
        }
    }
    /// Commands of dimension `m` only (the actuator's input).
    pub fn command(m: usize) -> Self {
        Expect {
            n: 0,
            m,
            kind: Some(Kind::Command),
            width: None,
        }
    }
    /// Accept only `w` on the wire.
    pub fn width(mut self, w: Option<ScalarWidth>) -> Self {
        self.width = w;
        self
    }
}

/// Encode a measurement into `out`; returns the packet length.
pub fn encode_measurement<T: Float, const NX: usize, A: Authenticator + ?Sized>(
    meas: &Measurement<T, NX>,
    opts: &EncodeOptions,
    auth: &A,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    // The applied-input report travels in the header sequence field.
    let opts = match meas.applied {
        Some(a) => opts.seq(Some(a)),
        None => *opts,
    };
    encode_values(Kind::Measurement, meas.stamp, meas.x(), &opts, auth, out)
}

/// Encode a command into `out`; returns the packet length.
pub fn encode_command<T: Float, const NU: usize, A: Authenticator + ?Sized>(
    cmd: &Command<T, NU>,
    opts: &EncodeOptions,
    auth: &A,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    encode_values(Kind::Command, cmd.stamp, cmd.u(), opts, auth, out)
}

/// Encode either packet into `out`; returns the packet length.
pub fn encode<T: Float, const NX: usize, const NU: usize, A: Authenticator + ?Sized>(
    packet: &Packet<T, NX, NU>,
    opts: &EncodeOptions,
    auth: &A,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    match packet {
        Packet::Measurement(m) => encode_measurement(m, opts, auth, out),
        Packet::Command(c) => encode_command(c, opts, auth, out),
    }
}

fn encode_values<T: Float, A: Authenticator + ?Sized>(
    kind: Kind,
    stamp: u32,
    values: &[T],
    opts: &EncodeOptions,
    auth: &A,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    let tag_len = auth.tag_len();
    if !tag_len_supported(tag_len) {
        return Err(EncodeError::UnsupportedTagLength);
    }
    // The packet types guarantee 1 <= len <= 255.
    let header = opts.header(kind, values.len() as u8, tag_len as u8);
    let total = header.packet_bytes();
    if out.len() < total {
        return Err(EncodeError::BufferTooSmall);
    }
    let mut at = header.write(out)?;
    out[at..at + STAMP_LEN].copy_from_slice(&stamp.to_le_bytes());
    at += STAMP_LEN;
    // Commands are rounded toward zero, so that a command inside U (a box or a ball
    // centred at the origin) stays inside U after the narrowing to f32.
    let inward = kind == Kind::Command;
    for v in values {
        match opts.width {
            ScalarWidth::F32 => {
                let w = if inward {
                    v.to_f64().map(f32_toward_zero)
                } else {
                    v.to_f32()
                };
                let w = w.filter(|w| w.is_finite());
                let w = w.ok_or(EncodeError::NonFinite)?;
                out[at..at + 4].copy_from_slice(&w.to_le_bytes());
                at += 4;
            }
            ScalarWidth::F64 => {
                let w = v.to_f64().filter(|w| w.is_finite());
                let w = w.ok_or(EncodeError::NonFinite)?;
                out[at..at + 8].copy_from_slice(&w.to_le_bytes());
                at += 8;
            }
        }
    }
    let (msg, tag) = out[..total].split_at_mut(at);
    auth.sign(msg, tag);
    Ok(total)
}

/// The f32 nearest to `v` whose magnitude does not exceed `|v|` (round toward zero).
///
/// Every component of the result has a magnitude at most that of `v`, so a box
/// `|u_k| <= ubar_k` and a ball `||u|| <= r` centred at the origin keep a command inside.
pub fn f32_toward_zero(v: f64) -> f32 {
    let w = v as f32;
    if w.is_finite() && w != 0.0 && f64::from(w).abs() > v.abs() {
        // One ulp toward zero: for a finite non-zero f32, decrementing the magnitude
        // bits moves it toward zero.
        f32::from_bits(w.to_bits() - 1)
    } else {
        w
    }
}

/// Decode one packet, discarding the header.
pub fn decode<T: Float, const NX: usize, const NU: usize, A: Authenticator + ?Sized>(
    buf: &[u8],
    expect: &Expect,
    auth: &A,
) -> Result<Packet<T, NX, NU>, DecodeError> {
    decode_full(buf, expect, auth).map(|(_, p)| p)
}

/// Decode one packet and return its header too.
///
/// Checks, in order: header ([`Header::parse`]), expected kind and width, tag length,
/// dimension (against `expect` and the capacity `NX`/`NU`), exact length, tag, values.
pub fn decode_full<T: Float, const NX: usize, const NU: usize, A: Authenticator + ?Sized>(
    buf: &[u8],
    expect: &Expect,
    auth: &A,
) -> Result<(Header, Packet<T, NX, NU>), DecodeError> {
    let h = Header::parse(buf)?;
    if let Some(k) = expect.kind {
        if k != h.kind {
            return Err(DecodeError::WrongKind);
        }
    }
    if let Some(w) = expect.width {
        if w != h.width {
            return Err(DecodeError::UnsupportedScalar);
        }
    }
    if h.tag_bytes() != auth.tag_len() {
        return Err(DecodeError::TagLengthMismatch);
    }
    let (want, cap) = match h.kind {
        Kind::Measurement => (expect.n, NX),
        Kind::Command => (expect.m, NU),
    };
    let dim = h.dim as usize;
    if dim != want || dim > cap {
        return Err(DecodeError::DimensionMismatch);
    }
    let total = h.packet_bytes();
    if buf.len() < total {
        return Err(DecodeError::TooShort);
    }
    if buf.len() > total {
        return Err(DecodeError::TrailingBytes);
    }
    let body_end = total - h.tag_bytes();
    if !auth.verify(&buf[..body_end], &buf[body_end..]) {
        return Err(DecodeError::BadTag);
    }
    let at = h.header_bytes();
    let stamp = read_u32(buf, at).ok_or(DecodeError::TooShort)?;
    let values = &buf[at + STAMP_LEN..body_end];
    let packet = match h.kind {
        Kind::Measurement => Packet::Measurement(Measurement {
            stamp,
            applied: h.seq,
            x: read_values::<T, NX>(values, h.width, dim)?,
            n: dim,
        }),
        Kind::Command => Packet::Command(Command {
            stamp,
            u: read_values::<T, NU>(values, h.width, dim)?,
            m: dim,
        }),
    };
    Ok((h, packet))
}

/// Read `dim <= N` values of width `w` from `b` (exactly `dim * w.bytes()` long).
fn read_values<T: Float, const N: usize>(
    b: &[u8],
    w: ScalarWidth,
    dim: usize,
) -> Result<[T; N], DecodeError> {
    let mut out = [T::zero(); N];
    let wb = w.bytes();
    if dim > N || b.len() != dim * wb {
        return Err(DecodeError::TooShort);
    }
    for (v, c) in out.iter_mut().zip(b.chunks_exact(wb)) {
        let x: Option<T> = match w {
            ScalarWidth::F32 => {
                let f = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                if f.is_finite() {
                    T::from(f)
                } else {
                    None
                }
            }
            ScalarWidth::F64 => {
                let f = f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]);
                if f.is_finite() {
                    T::from(f)
                } else {
                    None
                }
            }
        };
        *v = x.filter(|x| x.is_finite()).ok_or(DecodeError::NonFinite)?;
    }
    Ok(out)
}

fn read_u32(buf: &[u8], at: usize) -> Option<u32> {
    let b = buf.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Serial-number comparison: whether stamp `a` is strictly newer than `b`
/// (`a - b mod 2^32` in `1..2^31`).
pub const fn stamp_newer(a: u32, b: u32) -> bool {
    let d = a.wrapping_sub(b);
    d != 0 && d < (1 << 31)
}

/// Age `now - stamp` in samples, or `None` when `stamp` lies in the future of `now`
/// (a clock-synchronisation fault, counted by the receivers).
pub const fn stamp_age(now: u32, stamp: u32) -> Option<u32> {
    let d = now.wrapping_sub(stamp);
    if d < (1 << 31) {
        Some(d)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::auth::NoAuth;

    #[test]
    fn paper_command_is_96_bits() {
        let c = Command::<f32, 2>::new(7, &[0.25, -0.5]).unwrap();
        let mut out = [0u8; 64];
        let len = encode_command(&c, &EncodeOptions::default(), &NoAuth, &mut out).unwrap();
        let h = Header::parse(&out[..len]).unwrap();
        assert_eq!(h.payload_bits(), 96);
        assert_eq!(h.header_bytes(), 4);
        assert_eq!(h.tag_bytes(), 0);
        assert_eq!(len, 16);
        // Byte layout: header, stamp LE, two f32 LE.
        assert_eq!(&out[..4], &[0xA1, 2, 0, 2]);
        assert_eq!(&out[4..8], &7u32.to_le_bytes());
        assert_eq!(&out[8..12], &0.25f32.to_le_bytes());
        assert_eq!(&out[12..16], &(-0.5f32).to_le_bytes());
        let p: Packet<f32, 5, 2> = decode(&out[..len], &Expect::command(2), &NoAuth).unwrap();
        assert_eq!(p, Packet::Command(c));
    }

    #[test]
    fn toward_zero_never_grows_the_magnitude() {
        for v in [
            0.3,
            -0.3,
            1.0 / 3.0,
            -2.0 / 3.0,
            1e-40,
            -1e-40,
            0.0,
            0.5,
            1e30,
        ] {
            let w = f32_toward_zero(v);
            assert!(f64::from(w).abs() <= v.abs(), "{v} -> {w}");
            // ... and is the nearest such f32.
            let up = f32::from_bits(w.abs().to_bits() + 1);
            assert!(f64::from(up) > v.abs() || v == 0.0, "{v} -> {w}");
        }
        // Measurements keep round-to-nearest: 0.3 rounds up in f32.
        assert!(f64::from(0.3f32) > 0.3 && f64::from(f32_toward_zero(0.3)) < 0.3);
    }

    #[test]
    fn optional_header_fields() {
        let m = Measurement::<f64, 5>::new(9, &[1.0, 2.0, 3.0]).unwrap();
        let opts = EncodeOptions::default()
            .width(ScalarWidth::F64)
            .key_id(Some(3))
            .seq(Some(0xDEAD_BEEF));
        let mut out = [0u8; 64];
        let len = encode_measurement(&m, &opts, &NoAuth, &mut out).unwrap();
        assert_eq!(len, 9 + 4 + 24);
        let (h, p): (Header, Packet<f64, 5, 2>) =
            decode_full(&out[..len], &Expect::measurement(3), &NoAuth).unwrap();
        assert_eq!(h.key_id, Some(3));
        assert_eq!(h.seq, Some(0xDEAD_BEEF));
        // A measurement's header sequence is its applied-input report.
        assert_eq!(p, Packet::Measurement(m.with_applied(Some(0xDEAD_BEEF))));
        let mut out2 = [0u8; 64];
        let len2 = encode_measurement(
            &m.with_applied(Some(5)),
            &EncodeOptions::default(),
            &NoAuth,
            &mut out2,
        )
        .unwrap();
        let p: Packet<f64, 5, 2> = decode(&out2[..len2], &Expect::measurement(3), &NoAuth).unwrap();
        match p {
            Packet::Measurement(q) => assert_eq!(q.applied, Some(5)),
            _ => panic!("wrong kind"),
        }
        // Wrong expectations are precise rejections.
        let e = decode::<f64, 5, 2, _>(&out[..len], &Expect::measurement(2), &NoAuth);
        assert_eq!(e, Err(DecodeError::DimensionMismatch));
        let e = decode::<f64, 5, 2, _>(&out[..len], &Expect::command(3), &NoAuth);
        assert_eq!(e, Err(DecodeError::WrongKind));
        let e = decode::<f64, 5, 2, _>(
            &out[..len],
            &Expect::measurement(3).width(Some(ScalarWidth::F32)),
            &NoAuth,
        );
        assert_eq!(e, Err(DecodeError::UnsupportedScalar));
    }

    #[test]
    fn rejects_non_finite_and_bad_sizes() {
        let c = Command::<f32, 2>::new(1, &[0.0, 1.0]).unwrap();
        let mut out = [0u8; 16];
        let len = encode_command(&c, &EncodeOptions::default(), &NoAuth, &mut out).unwrap();
        out[8..12].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = decode::<f32, 2, 2, _>(&out[..len], &Expect::command(2), &NoAuth);
        assert_eq!(e, Err(DecodeError::NonFinite));
        assert_eq!(
            Command::<f32, 2>::new(1, &[f32::INFINITY]),
            Err(PacketError::NonFinite)
        );
        assert_eq!(
            Command::<f32, 2>::new(1, &[1.0, 2.0, 3.0]),
            Err(PacketError::DimensionOutOfRange)
        );
        assert_eq!(
            encode_command(&c, &EncodeOptions::default(), &NoAuth, &mut [0u8; 15]),
            Err(EncodeError::BufferTooSmall)
        );
        // f64 beyond the f32 range cannot be sent as f32.
        let big = Command::<f64, 1>::new(1, &[1e300]).unwrap();
        assert_eq!(
            encode_command(&big, &EncodeOptions::default(), &NoAuth, &mut [0u8; 16]),
            Err(EncodeError::NonFinite)
        );
    }

    #[test]
    fn serial_stamps() {
        assert!(stamp_newer(5, 4));
        assert!(!stamp_newer(4, 4));
        assert!(!stamp_newer(4, 5));
        assert!(stamp_newer(2, u32::MAX - 1));
        assert_eq!(stamp_age(10, 7), Some(3));
        assert_eq!(stamp_age(1, u32::MAX), Some(2));
        assert_eq!(stamp_age(7, 10), None);
    }
}
