//! The recorded packet sequence of the export round-trip checks (docs/deploy.md, "The C
//! API"), shared by `tests/export_cli.rs` and `examples/export_replay.rs` (which writes it
//! for the C program and the firmware, `scripts/test-capi`, `scripts/test-firmware`).
//!
//! - [`packets`]: one measurement per sample from drawn states (every 10th scaled into
//!   the terminal set `T_0`, at half its radius, so the run takes the terminal branch and a
//!   stored performance gain), with a loss every 7th sample, a duplicate every 11th and the
//!   previous sample's packet arriving late every 5th;
//! - [`encode`] / [`decode`]: the replay file (little-endian): `"NMRP"`, `u32` version
//!   1, `u32` samples; per sample `u32` count, then count times (`u32` len, len bytes);
//! - [`lines`]: a controller run over the sequence, one line per sample in the format of
//!   the generated `example.c`, both modes (`none`, then `predict`).
// Each user (the test, the example) uses a part.
#![allow(dead_code)]
use netmpc_core::auth::NoAuth;
use netmpc_core::codec::{encode_measurement, EncodeOptions, Measurement};
use netmpc_core::controller::{Controller, ControllerSettings};
use netmpc_core::design::{CoreDesign, Float};
use netmpc_core::predict::Compensation;
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::to_core::sampling::draw_instances;
use std::fmt::Write as _;

/// The robot capacity the sequence is recorded for.
pub type Robot<T> = CoreDesign<T, 5, 2, 16, 51>;

/// The packet sequence: `steps` samples, each the datagrams that arrived.
pub fn packets(a: &DesignArtifact, steps: u32) -> Vec<Vec<Vec<u8>>> {
    let xs = draw_instances(a, 40, 0.2, 7);
    assert!(xs.len() >= 20, "too few sampled states");
    let mut prev: Option<Vec<u8>> = None;
    (0..steps)
        .map(|t| {
            let inst = &xs[t as usize % xs.len()];
            let scale = if t % 10 == 0 {
                let p0 = &a.family(inst.family).sets[0];
                let v = nalgebra::DVector::from_column_slice(&inst.x);
                0.5 / (v.dot(&(p0 * &v))).sqrt()
            } else {
                1.0
            };
            let x: Vec<f32> = inst.x.iter().map(|v| (*v * scale) as f32).collect();
            let m = Measurement::<f32, 5>::new(t, &x).unwrap();
            let mut buf = [0u8; 128];
            let k = encode_measurement(&m, &EncodeOptions::default(), &NoAuth, &mut buf).unwrap();
            let pkt = buf[..k].to_vec();
            let mut arrived = Vec::new();
            if t % 5 == 4 {
                if let Some(p) = prev.take() {
                    arrived.push(p);
                }
            }
            if t % 7 != 3 {
                arrived.push(pkt.clone());
                if t % 11 == 5 {
                    arrived.push(pkt.clone());
                }
            }
            prev = Some(pkt);
            arrived
        })
        .collect()
}

/// The replay file of `seq`.
pub fn encode(seq: &[Vec<Vec<u8>>]) -> Vec<u8> {
    let mut b = b"NMRP".to_vec();
    let u32le = |b: &mut Vec<u8>, v: usize| b.extend(u32::try_from(v).unwrap().to_le_bytes());
    u32le(&mut b, 1);
    u32le(&mut b, seq.len());
    for arrived in seq {
        u32le(&mut b, arrived.len());
        for d in arrived {
            u32le(&mut b, d.len());
            b.extend(d);
        }
    }
    b
}

/// The sequence of a replay file (`None`: malformed).
pub fn decode(b: &[u8]) -> Option<Vec<Vec<Vec<u8>>>> {
    fn take<'a>(b: &'a [u8], at: &mut usize, n: usize) -> Option<&'a [u8]> {
        let s = b.get(*at..at.checked_add(n)?)?;
        *at += n;
        Some(s)
    }
    fn u32le(b: &[u8], at: &mut usize) -> Option<usize> {
        Some(u32::from_le_bytes(take(b, at, 4)?.try_into().ok()?) as usize)
    }
    let mut at = 0;
    if take(b, &mut at, 4)? != b"NMRP" || u32le(b, &mut at)? != 1 {
        return None;
    }
    let steps = u32le(b, &mut at)?;
    let mut seq = Vec::new();
    for _ in 0..steps {
        let count = u32le(b, &mut at)?;
        let mut arrived = Vec::new();
        for _ in 0..count {
            let n = u32le(b, &mut at)?;
            arrived.push(take(b, &mut at, n)?.to_vec());
        }
        seq.push(arrived);
    }
    (at == b.len()).then_some(seq)
}

/// IEEE bit patterns, zero-padded hex (8 digits for `f32`, 16 for `f64`).
pub trait Bits: Float {
    fn hex(self) -> String;
}
impl Bits for f32 {
    fn hex(self) -> String {
        format!("{:08x}", self.to_bits())
    }
}
impl Bits for f64 {
    fn hex(self) -> String {
        format!("{:016x}", self.to_bits())
    }
}

/// The controller's lines over `seq` (modes `none` then `predict`, default settings
/// otherwise), in the format of the generated `example.c`.
pub fn lines<T: Bits>(d: &Robot<T>, seq: &[Vec<Vec<u8>>]) -> String {
    let mut s = String::new();
    for (mode, comp) in [
        ("none", Compensation::None),
        ("predict", Compensation::Predict),
    ] {
        let settings = ControllerSettings::<T>::default().compensation(comp);
        let mut c = Controller::new(d, settings).unwrap();
        for (t, arrived) in seq.iter().enumerate() {
            let mut out = [0u8; 128];
            let (o, len) = c.step_datagrams(d, t as u32, arrived, &NoAuth, &mut out);
            let u = o.command.as_ref().map_or("-".to_string(), |c| {
                c.u().iter().map(|v| v.hex()).collect::<Vec<_>>().join(",")
            });
            let dg = if len == 0 {
                "-".to_string()
            } else {
                out[..len].iter().map(|b| format!("{b:02x}")).collect()
            };
            let _ = writeln!(
                s,
                "{mode} {t} {} {} {:04x} {u} {dg}",
                o.branch.index(),
                u32::from(o.certified),
                o.reasons.bits()
            );
        }
    }
    s
}
