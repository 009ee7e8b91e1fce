//! A fixed-capacity UTF-8 text field for payloads (names, reasons).
use iceoryx2::prelude::*;

/// Up to `N` bytes of UTF-8, zero padded. Longer input is cut at a char boundary.
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct FixedText<const N: usize> {
    len: u32,
    bytes: [u8; N],
}

impl<const N: usize> FixedText<N> {
    /// No text.
    pub const fn empty() -> Self {
        FixedText {
            len: 0,
            bytes: [0; N],
        }
    }

    /// Copies `text`, cutting at the last char boundary that fits. No allocation.
    pub fn new(text: &str) -> Self {
        let mut end = text.len().min(N);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0u8; N];
        bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        FixedText {
            len: end as u32,
            bytes,
        }
    }

    /// The text; empty if a peer sent bytes that are not UTF-8.
    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(N);
        core::str::from_utf8(&self.bytes[..len]).unwrap_or("")
    }

    /// Whether there is no text.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl<const N: usize> Default for FixedText<N> {
    fn default() -> Self {
        Self::empty()
    }
}

impl<const N: usize> core::fmt::Debug for FixedText<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl<const N: usize> core::fmt::Display for FixedText<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_when_it_fits() {
        assert_eq!(FixedText::<8>::new("base_2").as_str(), "base_2");
    }

    #[test]
    fn long_text_is_cut_at_a_char_boundary() {
        let t = FixedText::<4>::new("abé!");
        assert_eq!(t.as_str(), "ab\u{e9}");
        let t = FixedText::<3>::new("abé");
        assert_eq!(t.as_str(), "ab");
    }
}
