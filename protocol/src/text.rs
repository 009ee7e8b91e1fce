//! A fixed-capacity UTF-8 text field for payloads (names, reasons).
use iceoryx2::prelude::*;

/// Text longer than a fixed field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{len} bytes, longer than the {limit}-byte limit")]
pub struct TextTooLong {
    pub len: usize,
    pub limit: usize,
}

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

    /// Copies `text` whole, or refuses it when it is longer than `N` bytes: for
    /// text that identifies something (a name), which must never be cut.
    pub fn checked(text: &str) -> Result<Self, TextTooLong> {
        if text.len() > N {
            return Err(TextTooLong {
                len: text.len(),
                limit: N,
            });
        }
        Ok(Self::new(text))
    }

    /// Copies `text`, cutting at the last char boundary that fits. No allocation.
    /// Only for text a person reads (reasons); names go through [`Self::checked`].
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

    /// Formats `args` into the field (`format_args!`), cutting what does not
    /// fit at a char boundary. No allocation.
    pub fn from_fmt(args: core::fmt::Arguments<'_>) -> Self {
        let mut text = Self::empty();
        let _ = core::fmt::Write::write_fmt(&mut text, args);
        text
    }
}

impl<const N: usize> core::fmt::Write for FixedText<N> {
    /// Appends what fits; never fails, so a long text is cut, not lost.
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let len = (self.len as usize).min(N);
        let mut take = s.len().min(N - len);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        self.bytes[len..len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len = (len + take) as u32;
        Ok(())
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

/// On a serialised wire (armgw's zenoh link) the text travels as a string.
impl<const N: usize> serde::Serialize for FixedText<N> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
}

/// A string longer than `N` bytes is refused, never cut: the peer is not this version.
impl<'de, const N: usize> serde::Deserialize<'de> for FixedText<N> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = <std::borrow::Cow<'de, str>>::deserialize(deserializer)?;
        Self::checked(&text).map_err(serde::de::Error::custom)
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
    fn a_checked_text_is_whole_or_refused_never_cut() {
        assert_eq!(FixedText::<4>::checked("abcd").unwrap().as_str(), "abcd");
        assert_eq!(
            FixedText::<4>::checked("abcde"),
            Err(TextTooLong { len: 5, limit: 4 })
        );
        // A multi-byte character counts in bytes.
        assert_eq!(
            FixedText::<4>::checked("abé!"),
            Err(TextTooLong { len: 5, limit: 4 })
        );
    }

    #[test]
    fn long_text_is_cut_at_a_char_boundary() {
        let t = FixedText::<4>::new("abé!");
        assert_eq!(t.as_str(), "ab\u{e9}");
        let t = FixedText::<3>::new("abé");
        assert_eq!(t.as_str(), "ab");
    }

    #[test]
    fn formatted_text_is_cut_at_a_char_boundary() {
        let t = FixedText::<8>::from_fmt(format_args!("f={:.1} N", 12.31));
        assert_eq!(t.as_str(), "f=12.3 N");
        let t = FixedText::<5>::from_fmt(format_args!("ab{}", "cé!"));
        assert_eq!(t.as_str(), "abc\u{e9}");
    }
}
