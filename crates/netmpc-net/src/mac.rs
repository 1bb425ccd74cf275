//! Packet authentication: a BLAKE3 keyed hash with a truncated tag, implementing the
//! codec's [`Authenticator`] seam (`netmpc_core::auth`).
//!
//! - Key: 32 bytes from a key file (raw 32 bytes, or 64 hexadecimal characters with an
//!   optional trailing newline). The file must not be readable by group or others
//!   (mode `0600` or stricter) on Unix: a world-readable key is refused with a clear
//!   message, as `ssh` does.
//! - Tag: the first [`TAG_LEN`] = 16 bytes (128 bits) of `BLAKE3-keyed(key, msg)`, where
//!   `msg` is every byte of the datagram before the tag (header and payload). 16 bytes is
//!   a multiple of 4, as the codec header requires (`netmpc_core::auth::MAX_TAG_LEN`).
//! - Verification compares in constant time (no early exit on the first wrong byte).
//!
//! Domain separation: [`Blake3Mac::for_domain`] derives a sub-key per message family
//! (`"netmpc control"` for codec packets, `"netmpc clock"` for the clock-sync exchange),
//! so that a datagram of one family can never verify as the other.
use netmpc_core::auth::Authenticator;
use std::path::Path;

/// Tag length in bytes (128-bit truncated BLAKE3 keyed hash).
pub const TAG_LEN: usize = 16;
/// Key length in bytes.
pub const KEY_LEN: usize = 32;

/// Why a key file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    #[error("cannot read key file {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "key file {path} has {len} bytes: expected exactly 32 raw bytes or 64 hexadecimal \
         characters (generate one with `head -c 32 /dev/urandom > {path}`)"
    )]
    BadLength { path: String, len: usize },
    #[error("key file {path} is not valid hexadecimal at character {at}")]
    BadHex { path: String, at: usize },
    #[error(
        "key file {path} is accessible by group or others (mode {mode:o}); \
         run `chmod 600 {path}`"
    )]
    Permissions { path: String, mode: u32 },
}

/// A 32-byte MAC key.
#[derive(Clone, PartialEq, Eq)]
pub struct Key(pub [u8; KEY_LEN]);

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Key(<redacted>)")
    }
}

impl Key {
    /// A fresh random key (thread-local CSPRNG seeded by the OS).
    pub fn random() -> Self {
        use rand::RngCore;
        let mut k = [0u8; KEY_LEN];
        rand::rng().fill_bytes(&mut k);
        Key(k)
    }

    /// Parse key bytes as stored in a file: 32 raw bytes, or 64 hex characters (optional
    /// trailing whitespace).
    pub fn parse(bytes: &[u8], path: &str) -> Result<Self, KeyError> {
        if bytes.len() == KEY_LEN {
            let mut k = [0u8; KEY_LEN];
            k.copy_from_slice(bytes);
            return Ok(Key(k));
        }
        let trimmed = trim_ascii_end(bytes);
        if trimmed.len() == 2 * KEY_LEN {
            let mut k = [0u8; KEY_LEN];
            for (i, pair) in trimmed.chunks(2).enumerate() {
                let hi = hex_val(pair[0]).ok_or(KeyError::BadHex {
                    path: path.into(),
                    at: 2 * i,
                })?;
                let lo = hex_val(pair[1]).ok_or(KeyError::BadHex {
                    path: path.into(),
                    at: 2 * i + 1,
                })?;
                k[i] = hi << 4 | lo;
            }
            return Ok(Key(k));
        }
        Err(KeyError::BadLength {
            path: path.into(),
            len: bytes.len(),
        })
    }

    /// Load a key file, refusing group/other-accessible files on Unix.
    pub fn load(path: &Path) -> Result<Self, KeyError> {
        let p = path.display().to_string();
        let io = |source| KeyError::Io {
            path: p.clone(),
            source,
        };
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(path).map_err(io)?.permissions().mode() & 0o777;
            if mode & 0o077 != 0 {
                return Err(KeyError::Permissions { path: p, mode });
            }
        }
        let bytes = std::fs::read(path).map_err(io)?;
        Key::parse(&bytes, &p)
    }

    /// Write the key as 64 hex characters and a newline, mode 0600 on Unix.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let mut s = String::with_capacity(2 * KEY_LEN + 1);
        for b in self.0 {
            s.push_str(&format!("{b:02x}"));
        }
        s.push('\n');
        // Mode 0600 from creation, exclusive temporary file, renamed into place.
        use std::io::Write;
        let mut f = netmpc_artifact::fsio::AtomicFile::create_private(path)?;
        f.write_all(s.as_bytes())?;
        f.commit()
    }
}

fn trim_ascii_end(b: &[u8]) -> &[u8] {
    let mut end = b.len();
    while end > 0 && b[end - 1].is_ascii_whitespace() {
        end -= 1;
    }
    &b[..end]
}

fn hex_val(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// BLAKE3 keyed hash truncated to [`TAG_LEN`] bytes.
#[derive(Clone)]
pub struct Blake3Mac {
    key: [u8; KEY_LEN],
}

impl std::fmt::Debug for Blake3Mac {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Blake3Mac(<redacted>)")
    }
}

/// Domain of codec (measurement and command) packets.
pub const DOMAIN_CONTROL: &str = "netmpc 2026 control packets v1";
/// Domain of clock-sync packets.
pub const DOMAIN_CLOCK: &str = "netmpc 2026 clock sync v1";

impl Blake3Mac {
    /// A MAC keyed directly with `key`.
    pub fn new(key: &Key) -> Self {
        Blake3Mac { key: key.0 }
    }

    /// A MAC keyed with the BLAKE3 `derive_key(domain, key)` sub-key.
    pub fn for_domain(key: &Key, domain: &str) -> Self {
        Blake3Mac {
            key: blake3::derive_key(domain, &key.0),
        }
    }

    /// The full-length tag of `msg`, truncated to `TAG_LEN`.
    pub fn tag(&self, msg: &[u8]) -> [u8; TAG_LEN] {
        let h = blake3::keyed_hash(&self.key, msg);
        let mut t = [0u8; TAG_LEN];
        t.copy_from_slice(&h.as_bytes()[..TAG_LEN]);
        t
    }
}

impl Authenticator for Blake3Mac {
    fn tag_len(&self) -> usize {
        TAG_LEN
    }
    fn sign(&self, msg: &[u8], tag: &mut [u8]) {
        let t = self.tag(msg);
        let n = tag.len().min(TAG_LEN);
        tag[..n].copy_from_slice(&t[..n]);
    }
    fn verify(&self, msg: &[u8], tag: &[u8]) -> bool {
        if tag.len() != TAG_LEN {
            return false;
        }
        let t = self.tag(msg);
        // Constant time in the tag contents.
        let mut diff = 0u8;
        for (a, b) in t.iter().zip(tag) {
            diff |= a ^ b;
        }
        diff == 0
    }
}

/// Verify a datagram whose last `auth.tag_len()` bytes are the tag of everything before.
pub fn verify_trailing(auth: &dyn Authenticator, datagram: &[u8]) -> bool {
    let n = auth.tag_len();
    if datagram.len() < n {
        return false;
    }
    let (msg, tag) = datagram.split_at(datagram.len() - n);
    auth.verify(msg, tag)
}

/// Append the tag of `buf` to `buf`.
pub fn sign_append(auth: &dyn Authenticator, buf: &mut Vec<u8>) {
    let n = auth.tag_len();
    let start = buf.len();
    buf.resize(start + n, 0);
    let (msg, tag) = buf.split_at_mut(start);
    auth.sign(msg, tag);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(b: u8) -> Key {
        Key([b; KEY_LEN])
    }

    #[test]
    fn tag_matches_blake3_reference() {
        // Independent recomputation with the blake3 crate's streaming hasher.
        let k = key(7);
        let mac = Blake3Mac::new(&k);
        let msg = b"measurement 42";
        let mut h = blake3::Hasher::new_keyed(&k.0);
        h.update(msg);
        let full = h.finalize();
        assert_eq!(&mac.tag(msg)[..], &full.as_bytes()[..TAG_LEN]);
        assert!(netmpc_core::auth::tag_len_supported(mac.tag_len()));
    }

    #[test]
    fn verify_rejects_wrong_key_message_and_length() {
        let a = Blake3Mac::new(&key(1));
        let b = Blake3Mac::new(&key(2));
        let mut t = [0u8; TAG_LEN];
        a.sign(b"hello", &mut t);
        assert!(a.verify(b"hello", &t));
        assert!(!b.verify(b"hello", &t));
        assert!(!a.verify(b"hellp", &t));
        assert!(!a.verify(b"hello", &t[..8]));
        assert!(!a.verify(b"hello", &[]));
        let mut flipped = t;
        flipped[15] ^= 1;
        assert!(!a.verify(b"hello", &flipped));
    }

    #[test]
    fn domains_are_separated() {
        let k = key(3);
        let c = Blake3Mac::for_domain(&k, DOMAIN_CONTROL);
        let s = Blake3Mac::for_domain(&k, DOMAIN_CLOCK);
        assert_ne!(c.tag(b"x"), s.tag(b"x"));
        let mut buf = b"payload".to_vec();
        sign_append(&c, &mut buf);
        assert!(verify_trailing(&c, &buf));
        assert!(!verify_trailing(&s, &buf));
        assert!(!verify_trailing(&c, &buf[..5]));
    }

    #[test]
    fn key_parsing() {
        let raw = [9u8; 32];
        assert_eq!(Key::parse(&raw, "k").unwrap(), Key(raw));
        let hex = "09".repeat(32) + "\n";
        assert_eq!(Key::parse(hex.as_bytes(), "k").unwrap(), Key(raw));
        assert!(matches!(
            Key::parse(b"short", "k"),
            Err(KeyError::BadLength { len: 5, .. })
        ));
        let bad = "zz".repeat(32);
        assert!(matches!(
            Key::parse(bad.as_bytes(), "k"),
            Err(KeyError::BadHex { at: 0, .. })
        ));
    }

    #[cfg(unix)]
    #[test]
    fn key_file_round_trip_and_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("netmpc-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("k");
        let k = Key::random();
        k.save(&path).unwrap();
        assert_eq!(Key::load(&path).unwrap(), k);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = Key::load(&path).unwrap_err();
        assert!(matches!(e, KeyError::Permissions { mode: 0o644, .. }));
        assert!(e.to_string().contains("chmod 600"));
        let missing = Key::load(&dir.join("none")).unwrap_err();
        assert!(matches!(missing, KeyError::Io { .. }));
        std::fs::remove_dir_all(&dir).ok();
    }
}
