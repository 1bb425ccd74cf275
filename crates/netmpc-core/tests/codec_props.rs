//! Property tests of the packet codec (`netmpc_core::codec`): round trips, truncation,
//! single-byte corruption (with and without a keyed tag) and arbitrary bytes.
use netmpc_core::auth::{Authenticator, NoAuth};
use netmpc_core::codec::{
    decode, decode_full, encode, Command, DecodeError, EncodeOptions, Expect, Header, Kind,
    Measurement, Packet, ScalarWidth, BASE_HEADER_LEN,
};
use proptest::prelude::*;

const NX: usize = 8;
const NU: usize = 4;

/// A keyed polynomial checksum with an 8-byte tag: `h = h*K + b (mod 2^64)` with `K` odd.
/// A single-byte change at position `p` changes `h` by `delta * K^(L-1-p)`, which is
/// never `0 mod 2^64` (odd times a nonzero `|delta| < 256`): every single-byte corruption
/// of the message is detected, and a corrupted tag never matches.
struct KeyedSum {
    key: u64,
}

impl KeyedSum {
    fn tag(&self, msg: &[u8]) -> [u8; 8] {
        const K: u64 = 0x9E37_79B9_7F4A_7C15 | 1;
        let mut h = self.key;
        for b in msg {
            h = h.wrapping_mul(K).wrapping_add(*b as u64);
        }
        (h ^ self.key.rotate_left(17)).to_le_bytes()
    }
}

impl Authenticator for KeyedSum {
    fn tag_len(&self) -> usize {
        8
    }
    fn sign(&self, msg: &[u8], tag: &mut [u8]) {
        tag.copy_from_slice(&self.tag(msg));
    }
    fn verify(&self, msg: &[u8], tag: &[u8]) -> bool {
        tag == self.tag(msg)
    }
}

const AUTH: KeyedSum = KeyedSum {
    key: 0x0123_4567_89AB_CDEF,
};

/// A packet description: kind, stamp, values (f32-representable when the wire is f32),
/// options.
#[derive(Clone, Debug)]
struct Spec {
    kind: Kind,
    stamp: u32,
    values: Vec<f64>,
    opts: EncodeOptions,
}

fn finite_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6f64..1e6,
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
    ]
}

fn finite_f32() -> impl Strategy<Value = f64> {
    prop_oneof![
        (-1e6f32..1e6).prop_map(|v| v as f64),
        any::<f32>()
            .prop_filter("finite", |v| v.is_finite())
            .prop_map(|v| v as f64),
        Just(-0.0),
    ]
}

fn spec() -> impl Strategy<Value = Spec> {
    (
        prop_oneof![Just(Kind::Measurement), Just(Kind::Command)],
        any::<u32>(),
        prop_oneof![Just(ScalarWidth::F32), Just(ScalarWidth::F64)],
        proptest::option::of(any::<u8>()),
        proptest::option::of(any::<u32>()),
    )
        .prop_flat_map(|(kind, stamp, width, key_id, seq)| {
            let cap = if kind == Kind::Measurement { NX } else { NU };
            let val = match width {
                ScalarWidth::F32 => finite_f32().boxed(),
                ScalarWidth::F64 => finite_f64().boxed(),
            };
            proptest::collection::vec(val, 1..=cap).prop_map(move |values| Spec {
                kind,
                stamp,
                values,
                opts: EncodeOptions::default()
                    .width(width)
                    .key_id(key_id)
                    .seq(seq),
            })
        })
}

fn packet<T: num_traits::Float>(s: &Spec) -> Packet<T, NX, NU> {
    let v: Vec<T> = s.values.iter().map(|x| T::from(*x).unwrap()).collect();
    match s.kind {
        Kind::Measurement => Packet::Measurement(Measurement::new(s.stamp, &v).unwrap()),
        Kind::Command => Packet::Command(Command::new(s.stamp, &v).unwrap()),
    }
}

fn expect(s: &Spec) -> Expect {
    let d = s.values.len();
    Expect {
        n: d,
        m: d,
        kind: Some(s.kind),
        width: None,
    }
}

fn encoded<T: num_traits::Float, A: Authenticator>(s: &Spec, auth: &A) -> Vec<u8> {
    let mut out = vec![0u8; 128];
    let len = encode(&packet::<T>(s), &s.opts, auth, &mut out).unwrap();
    out.truncate(len);
    out
}

/// Bitwise equality of two packets (so `-0.0 != 0.0`).
fn bits_eq<T: num_traits::Float>(a: &Packet<T, NX, NU>, b: &Packet<T, NX, NU>) -> bool {
    let vals = |p: &Packet<T, NX, NU>| -> (u32, Vec<f64>) {
        match p {
            Packet::Measurement(m) => {
                (m.stamp, m.x().iter().map(|v| v.to_f64().unwrap()).collect())
            }
            Packet::Command(c) => (c.stamp, c.u().iter().map(|v| v.to_f64().unwrap()).collect()),
        }
    };
    let (sa, va) = vals(a);
    let (sb, vb) = vals(b);
    std::mem::discriminant(a) == std::mem::discriminant(b)
        && sa == sb
        && va.len() == vb.len()
        && va.iter().zip(&vb).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn round_trip<T: num_traits::Float + std::fmt::Debug, A: Authenticator>(
    s: &Spec,
    auth: &A,
) -> Result<(), TestCaseError> {
    let buf = encoded::<T, A>(s, auth);
    let (h, p) = decode_full::<T, NX, NU, A>(&buf, &expect(s), auth)
        .map_err(|e| TestCaseError::fail(format!("decode failed: {e}")))?;
    prop_assert_eq!(h.packet_bytes(), buf.len());
    prop_assert_eq!(
        h.header_bytes() + h.payload_bytes() + h.tag_bytes(),
        buf.len()
    );
    prop_assert_eq!(
        h.payload_bits(),
        32 + 8 * s.opts.width.bytes() * s.values.len()
    );
    prop_assert_eq!(h.tag_bytes(), auth.tag_len());
    prop_assert_eq!(h.key_id, s.opts.key_id);
    prop_assert_eq!(h.seq, s.opts.seq);
    prop_assert!(
        bits_eq(&p, &packet::<T>(s)),
        "{:?} vs {:?}",
        p,
        packet::<T>(s)
    );
    Ok(())
}

/// The truncation and corruption properties for one spec and authenticator.
fn damage<T: num_traits::Float + std::fmt::Debug, A: Authenticator>(
    s: &Spec,
    auth: &A,
    keyed: bool,
    pos: usize,
    xor: u8,
) -> Result<(), TestCaseError> {
    let buf = encoded::<T, A>(s, auth);
    let ex = expect(s);
    // Every strict prefix is rejected.
    for k in 0..buf.len() {
        prop_assert!(decode::<T, NX, NU, A>(&buf[..k], &ex, auth).is_err());
    }
    // A trailing byte is rejected.
    let mut long = buf.clone();
    long.push(0);
    prop_assert_eq!(
        decode::<T, NX, NU, A>(&long, &ex, auth),
        Err(DecodeError::TrailingBytes)
    );
    // A single-byte corruption is rejected, or (unauthenticated) decodes to a different
    // valid packet whose encoding is exactly the corrupted buffer. That includes the flags
    // byte: f32 with a sequence number and f64 without one have the same length, so
    // flipping bits 0 and 3 re-reads the same bytes as another valid layout (found by
    // this test on 2026-12-22; only a tag protects the header).
    let pos = pos % buf.len();
    let mut bad = buf.clone();
    bad[pos] ^= xor;
    match decode_full::<T, NX, NU, A>(&bad, &ex, auth) {
        Err(_) => {}
        Ok((h, p)) => {
            prop_assert!(!keyed, "keyed tag accepted a corruption at byte {}", pos);
            prop_assert!(
                pos >= BASE_HEADER_LEN || pos == 2,
                "fixed header corruption accepted at byte {}",
                pos
            );
            let opts = EncodeOptions::default()
                .width(h.width)
                .key_id(h.key_id)
                .seq(h.seq);
            let mut re = vec![0u8; 128];
            let len = if h.width == s.opts.width {
                encode(&p, &opts, auth, &mut re).unwrap()
            } else {
                // The flags now say another width; decoded into a narrower `T` the values
                // lose bits, so the canonical encoding is checked from f64.
                let (_, p64) = decode_full::<f64, NX, NU, A>(&bad, &ex, auth).unwrap();
                encode(&p64, &opts, auth, &mut re).unwrap()
            };
            prop_assert_eq!(&re[..len], &bad[..]);
            prop_assert!(
                !bits_eq(&p, &packet::<T>(s))
                    || h.key_id != s.opts.key_id
                    || h.seq != s.opts.seq
                    || h.width != s.opts.width
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn round_trips_f64(s in spec()) {
        round_trip::<f64, _>(&s, &NoAuth)?;
        round_trip::<f64, _>(&s, &AUTH)?;
    }

    #[test]
    fn round_trips_f32(s in spec().prop_filter("f32 wire", |s| s.opts.width == ScalarWidth::F32)) {
        round_trip::<f32, _>(&s, &NoAuth)?;
        round_trip::<f32, _>(&s, &AUTH)?;
    }

    #[test]
    fn damage_is_rejected_f64(s in spec(), pos in any::<usize>(), xor in 1u8..=255) {
        damage::<f64, _>(&s, &NoAuth, false, pos, xor)?;
        damage::<f64, _>(&s, &AUTH, true, pos, xor)?;
    }

    #[test]
    fn damage_is_rejected_f32(
        s in spec().prop_filter("f32 wire", |s| s.opts.width == ScalarWidth::F32),
        pos in any::<usize>(),
        xor in 1u8..=255,
    ) {
        damage::<f32, _>(&s, &NoAuth, false, pos, xor)?;
        damage::<f32, _>(&s, &AUTH, true, pos, xor)?;
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200), n in 0usize..10, m in 0usize..6) {
        let ex = Expect { n, m, kind: None, width: None };
        let _ = decode::<f64, NX, NU, _>(&bytes, &ex, &NoAuth);
        let _ = decode::<f32, NX, NU, _>(&bytes, &ex, &NoAuth);
        let _ = decode::<f64, NX, NU, _>(&bytes, &ex, &AUTH);
        let _ = decode::<f32, 1, 1, _>(&bytes, &ex, &AUTH);
        let _ = Header::parse(&bytes);
    }

    /// Random bodies behind a plausible header reach the deeper checks.
    #[test]
    fn random_bodies_never_panic(
        kind in 0u8..4, flags in any::<u8>(), dim in any::<u8>(),
        body in proptest::collection::vec(any::<u8>(), 0..120),
    ) {
        let mut bytes = vec![0xA1, kind, flags, dim];
        bytes.extend_from_slice(&body);
        let d = dim as usize;
        let ex = Expect { n: d, m: d, kind: None, width: None };
        let r64 = decode::<f64, 255, 255, _>(&bytes, &ex, &NoAuth);
        let r32 = decode::<f32, NX, NU, _>(&bytes, &ex, &NoAuth);
        let _ = decode::<f64, NX, NU, _>(&bytes, &ex, &AUTH);
        // Whatever decodes re-encodes to the same bytes (the format is canonical).
        if let Ok((h, p)) = decode_full::<f64, 255, 255, _>(&bytes, &ex, &NoAuth) {
            let opts = EncodeOptions::default().width(h.width).key_id(h.key_id).seq(h.seq);
            let mut re = vec![0u8; 4096];
            let len = encode(&p, &opts, &NoAuth, &mut re).unwrap();
            prop_assert_eq!(&re[..len], &bytes[..]);
        }
        let _ = (r64, r32);
    }
}

#[test]
fn unauthenticated_packet_is_rejected_by_keyed_receiver() {
    let s = Spec {
        kind: Kind::Command,
        stamp: 5,
        values: vec![0.5, -0.25],
        opts: EncodeOptions::default(),
    };
    let plain = encoded::<f32, _>(&s, &NoAuth);
    assert_eq!(
        decode::<f32, NX, NU, _>(&plain, &expect(&s), &AUTH),
        Err(DecodeError::TagLengthMismatch)
    );
    let mut forged = encoded::<f32, _>(&s, &AUTH);
    let n = forged.len();
    forged[n - 1] ^= 1;
    assert_eq!(
        decode::<f32, NX, NU, _>(&forged, &expect(&s), &AUTH),
        Err(DecodeError::BadTag)
    );
}

/// Decode an f32-wire command of `u` (encoded from f64).
fn f32_wire_command(u: &[f64]) -> Vec<f64> {
    let c = Command::<f64, NU>::new(3, u).unwrap();
    let mut out = vec![0u8; 128];
    let opts = EncodeOptions::default().width(ScalarWidth::F32);
    let len = netmpc_core::codec::encode_command(&c, &opts, &NoAuth, &mut out).unwrap();
    match decode::<f64, NX, NU, _>(&out[..len], &Expect::command(u.len()), &NoAuth).unwrap() {
        Packet::Command(d) => d.u().to_vec(),
        _ => unreachable!("expected a command"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// A command on the boundary of a box U stays inside U after the f32 wire
    /// (bounds drawn so that f32 cannot represent them exactly).
    #[test]
    fn f32_commands_stay_inside_a_box(
        bounds in proptest::collection::vec(1e-3f64..1e3, 1..=NU),
        signs in proptest::collection::vec(any::<bool>(), NU),
        frac in proptest::collection::vec(0.0f64..=1.0, NU),
        on_face in 0usize..NU,
    ) {
        let u: Vec<f64> = bounds
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let mag = if k == on_face % bounds.len() { *b } else { b * frac[k] };
                if signs[k] { mag } else { -mag }
            })
            .collect();
        let d = f32_wire_command(&u);
        for (k, (v, b)) in d.iter().zip(&bounds).enumerate() {
            prop_assert!(v.abs() <= *b, "component {k}: |{v}| > {b}");
        }
    }

    /// A command on the sphere `||u|| = r` stays inside the ball after the f32 wire.
    #[test]
    fn f32_commands_stay_inside_a_ball(
        r in 1e-3f64..1e3,
        dir in proptest::collection::vec(-1.0f64..1.0, 1..=NU),
    ) {
        let nd = dir.iter().map(|v| v * v).sum::<f64>().sqrt();
        prop_assume!(nd > 1e-6);
        let u: Vec<f64> = dir.iter().map(|v| v * r / nd).collect();
        // Make sure the f64 command itself is inside (rounding of the scaling above).
        let nu = u.iter().map(|v| v * v).sum::<f64>().sqrt();
        let u: Vec<f64> = if nu > r { u.iter().map(|v| v * (r / nu) * (1.0 - 1e-15)).collect() } else { u };
        let d = f32_wire_command(&u);
        let nd = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        prop_assert!(nd <= r, "||u|| = {nd} > {r}");
    }
}
