//! The authentication seam of the packet codec.
//!
//! The codec ([`crate::codec`]) appends an authentication tag of
//! [`Authenticator::tag_len`] bytes after the payload and verifies it on decode, before it
//! looks at any value. The tag covers every byte before it (header and payload).
//!
//! This crate ships only [`NoAuth`] (no tag). A keyed MAC (BLAKE3) lives in `netmpc-net`;
//! anything implementing [`Authenticator`] plugs in, as a generic or as
//! `&dyn Authenticator`.
//!
//! Tag lengths must be a multiple of 4 and at most [`MAX_TAG_LEN`] bytes: the header
//! records the tag length in units of 4 bytes (see `docs/online.md`, packet format).

/// Largest tag the header can describe (15 units of 4 bytes).
pub const MAX_TAG_LEN: usize = 60;

/// Signs and verifies packets.
///
/// Contract (the codec relies on it):
/// - `tag_len()` is constant for a given value, a multiple of 4, and `<= MAX_TAG_LEN`;
/// - `sign(msg, tag)` writes exactly `tag.len() == tag_len()` bytes;
/// - `verify(msg, tag)` returns `true` only for the tag `sign` would write, and must not
///   panic for any `msg` or `tag` (including a `tag` of the wrong length).
pub trait Authenticator {
    /// Tag length in bytes (0 means unauthenticated).
    fn tag_len(&self) -> usize;
    /// Write the tag of `msg` into `tag` (`tag.len() == self.tag_len()`).
    fn sign(&self, msg: &[u8], tag: &mut [u8]);
    /// Whether `tag` is the valid tag of `msg`.
    fn verify(&self, msg: &[u8], tag: &[u8]) -> bool;
}

/// No authentication: a zero-length tag that always verifies (when empty).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoAuth;

impl Authenticator for NoAuth {
    fn tag_len(&self) -> usize {
        0
    }
    fn sign(&self, _msg: &[u8], _tag: &mut [u8]) {}
    fn verify(&self, _msg: &[u8], tag: &[u8]) -> bool {
        tag.is_empty()
    }
}

impl<A: Authenticator + ?Sized> Authenticator for &A {
    fn tag_len(&self) -> usize {
        (**self).tag_len()
    }
    fn sign(&self, msg: &[u8], tag: &mut [u8]) {
        (**self).sign(msg, tag)
    }
    fn verify(&self, msg: &[u8], tag: &[u8]) -> bool {
        (**self).verify(msg, tag)
    }
}

/// Whether a tag length can be described by the packet header.
pub const fn tag_len_supported(len: usize) -> bool {
    len & 3 == 0 && len <= MAX_TAG_LEN
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_auth_has_empty_tag() {
        let a = NoAuth;
        assert_eq!(a.tag_len(), 0);
        assert!(a.verify(b"abc", &[]));
        assert!(!a.verify(b"abc", &[0]));
        let d: &dyn Authenticator = &a;
        assert_eq!(d.tag_len(), 0);
    }

    #[test]
    fn supported_lengths() {
        assert!(tag_len_supported(0));
        assert!(tag_len_supported(16));
        assert!(tag_len_supported(32));
        assert!(tag_len_supported(60));
        assert!(!tag_len_supported(64));
        assert!(!tag_len_supported(5));
    }
}
