//! Authenticated roles: wrappers that put the keyed MAC on the datagrams of any scheme
//! whose roles encode with the codec and [`netmpc_core::auth::NoAuth`] (as
//! `netmpc_roles::ncs_roles` does, for the simulator).
//!
//! - outgoing: the inner role's packet (header tag length 0) gets its header tag-length
//!   nibble set to `tag_len / 4` and the tag appended. The result is byte-for-byte what
//!   `netmpc_core::codec::encode_*` writes with the same authenticator (tested);
//! - incoming: a datagram is verified ([`strip`]); its tag is removed and the nibble
//!   cleared before the inner role sees it; a datagram that does not verify never reaches
//!   the role and is reported as `bad_tag`.
//!
//! With a zero-length authenticator (`--insecure-no-auth`) the wrappers are the identity.
use crate::mac::verify_trailing;
use netmpc_core::auth::{tag_len_supported, Authenticator};
use netmpc_core::codec::Header;
use netmpc_roles::roles::{
    ActuatorReport, ActuatorRole, ControllerReport, ControllerRole, SensorRole, Tick,
};
use std::sync::Arc;

/// Shared authenticator.
pub type Auth = Arc<dyn Authenticator + Send + Sync>;

const TAG_SHIFT: u8 = 4;

/// Sign an unauthenticated codec packet in place. `false` (packet cleared) when it is not
/// a well-formed tag-less codec packet.
pub fn sign(auth: &dyn Authenticator, pkt: &mut Vec<u8>) -> bool {
    let n = auth.tag_len();
    if n == 0 {
        return true;
    }
    match Header::parse(pkt) {
        Ok(h) if h.tag_len == 0 && h.packet_bytes() == pkt.len() && tag_len_supported(n) => {
            pkt[2] = (pkt[2] & 0x0F) | (((n / 4) as u8) << TAG_SHIFT);
            crate::mac::sign_append(auth, pkt);
            true
        }
        _ => {
            pkt.clear();
            false
        }
    }
}

/// Verify an authenticated codec packet and return it without its tag (header tag
/// length 0); `None` when it is malformed or does not verify.
pub fn strip(auth: &dyn Authenticator, d: &[u8]) -> Option<Vec<u8>> {
    let n = auth.tag_len();
    if n == 0 {
        return Some(d.to_vec());
    }
    let h = Header::parse(d).ok()?;
    if h.tag_bytes() != n || h.packet_bytes() != d.len() || !verify_trailing(auth, d) {
        return None;
    }
    let mut v = d[..d.len() - n].to_vec();
    v[2] &= 0x0F;
    Some(v)
}

/// Sensor that signs.
pub struct SignedSensor {
    pub inner: Box<dyn SensorRole>,
    pub auth: Auth,
}

impl SensorRole for SignedSensor {
    fn measure(&mut self, t: Tick, x: &[f64], out: &mut Vec<u8>) {
        self.inner.measure(t, x, out);
        if !out.is_empty() {
            sign(self.auth.as_ref(), out);
        }
    }
    fn note_applied(&mut self, seq: Option<Tick>) {
        self.inner.note_applied(seq);
    }
}

fn verify_all(auth: &dyn Authenticator, arrived: &[Vec<u8>]) -> (Vec<Vec<u8>>, u32) {
    let mut ok = Vec::with_capacity(arrived.len());
    let mut bad = 0;
    for d in arrived {
        match strip(auth, d) {
            Some(v) => ok.push(v),
            None => bad += 1,
        }
    }
    (ok, bad)
}

/// Controller that verifies and signs.
pub struct SignedController {
    pub inner: Box<dyn ControllerRole>,
    pub auth: Auth,
}

impl ControllerRole for SignedController {
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], out: &mut Vec<u8>) -> ControllerReport {
        let (ok, bad) = verify_all(self.auth.as_ref(), arrived);
        let mut rep = self.inner.step(t, &ok, out);
        if !out.is_empty() {
            sign(self.auth.as_ref(), out);
        }
        if bad > 0 {
            rep.rejected.push(("bad_tag", bad));
        }
        rep
    }
    fn state_bytes(&self) -> usize {
        self.inner.state_bytes()
    }
}

/// Actuator that verifies.
pub struct SignedActuator {
    pub inner: Box<dyn ActuatorRole>,
    pub auth: Auth,
}

impl ActuatorRole for SignedActuator {
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], u: &mut [f64]) -> ActuatorReport {
        let (ok, bad) = verify_all(self.auth.as_ref(), arrived);
        let mut rep = self.inner.step(t, &ok, u);
        if bad > 0 {
            rep.rejected.push(("bad_tag", bad));
        }
        rep
    }
    fn state_bytes(&self) -> usize {
        self.inner.state_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mac::{Blake3Mac, Key, DOMAIN_CONTROL};
    use netmpc_core::auth::NoAuth;
    use netmpc_core::codec::{encode_command, Command, EncodeOptions};

    #[test]
    fn sign_equals_codec_encoding_and_strip_inverts() {
        let mac = Blake3Mac::for_domain(&Key([4; 32]), DOMAIN_CONTROL);
        let cmd = Command::<f64, 2>::new(77, &[0.25, -0.5]).unwrap();
        let opts = EncodeOptions::default().seq(Some(80));
        let mut plain = vec![0u8; 64];
        let n = encode_command(&cmd, &opts, &NoAuth, &mut plain).unwrap();
        plain.truncate(n);
        let mut direct = vec![0u8; 64];
        let k = encode_command(&cmd, &opts, &mac, &mut direct).unwrap();
        direct.truncate(k);
        let mut signed = plain.clone();
        assert!(sign(&mac, &mut signed));
        assert_eq!(signed, direct);
        assert_eq!(strip(&mac, &signed), Some(plain.clone()));
        let other = Blake3Mac::for_domain(&Key([5; 32]), DOMAIN_CONTROL);
        assert_eq!(strip(&other, &signed), None);
        assert_eq!(strip(&mac, &plain), None);
        assert_eq!(strip(&mac, &signed[..signed.len() - 1]), None);
        let mut junk = vec![1, 2, 3];
        assert!(!sign(&mac, &mut junk));
        assert!(junk.is_empty());
    }
}
