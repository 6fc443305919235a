//! Bounded UTF-8 text for samples.

use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// UTF-8 text of at most `N` bytes, stored inline.
///
/// Longer input is cut at a character boundary. Reading never trusts the stored
/// length: it is clamped to `N`, and invalid UTF-8 is cut at the first bad byte.
#[derive(Clone, Copy, PartialEq, Eq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Text")]
pub struct Text<const N: usize> {
    // The length as native-endian bytes: byte-aligned, so that a `Text` of any
    // `N` adds no padding to the samples that hold it.
    len: [u8; 4],
    bytes: [u8; N],
}

impl<const N: usize> Text<N> {
    /// The empty text.
    pub const EMPTY: Self = Self {
        len: [0; 4],
        bytes: [0; N],
    };

    /// Text from a string, cut at a character boundary to fit `N` bytes.
    pub fn new(s: &str) -> Self {
        let mut end = s.len().min(N);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0; N];
        bytes[..end].copy_from_slice(&s.as_bytes()[..end]);
        Self {
            len: (end as u32).to_ne_bytes(),
            bytes,
        }
    }

    /// The text; never panics, whatever the stored bytes.
    pub fn as_str(&self) -> &str {
        let bytes = &self.bytes[..(u32::from_ne_bytes(self.len) as usize).min(N)];
        match core::str::from_utf8(bytes) {
            Ok(s) => s,
            Err(e) => {
                let valid = &bytes[..e.valid_up_to()];
                // `valid_up_to` marks a prefix that is valid UTF-8 by definition.
                core::str::from_utf8(valid).unwrap_or_default()
            }
        }
    }
}

impl<const N: usize> Default for Text<N> {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl<const N: usize> core::fmt::Debug for Text<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl<const N: usize> core::fmt::Display for Text<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_cuts_at_char_boundary() {
        assert_eq!(Text::<8>::new("hello").as_str(), "hello");
        // "é" is two bytes; cutting at 3 bytes must not split it.
        assert_eq!(Text::<3>::new("aéb").as_str(), "aé");
        assert_eq!(Text::<2>::new("aé").as_str(), "a");
    }

    #[test]
    fn corrupt_length_and_bytes_never_panic() {
        let mut t = Text::<4>::new("ab");
        t.len = u32::MAX.to_ne_bytes();
        assert_eq!(t.as_str(), "ab\0\0");
        t.bytes = [b'a', 0xff, b'b', b'c'];
        assert_eq!(t.as_str(), "a");
    }
}
