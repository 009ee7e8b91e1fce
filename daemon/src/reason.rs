//! Reasons with values, written without allocation (for the control loop).
use core::fmt::Write;
use inchworm_protocol::Reason;

/// A stack buffer that `write!` can fill; text past its capacity is cut.
pub struct ReasonWriter {
    bytes: [u8; inchworm_protocol::REASON_BYTES],
    len: usize,
}

impl Default for ReasonWriter {
    fn default() -> Self {
        ReasonWriter {
            bytes: [0; inchworm_protocol::REASON_BYTES],
            len: 0,
        }
    }
}

impl Write for ReasonWriter {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let room = self.bytes.len() - self.len;
        let mut take = s.len().min(room);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        self.bytes[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        Ok(())
    }
}

impl ReasonWriter {
    pub fn finish(&self) -> Reason {
        Reason::new(core::str::from_utf8(&self.bytes[..self.len]).unwrap_or(""))
    }
}

/// `reason!("latch failed at {}", name)` builds a [`Reason`] without allocating.
#[macro_export]
macro_rules! reason {
    ($($arg:tt)*) => {{
        let mut w = $crate::reason::ReasonWriter::default();
        let _ = core::fmt::Write::write_fmt(&mut w, format_args!($($arg)*));
        w.finish()
    }};
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_reason_holds_the_formatted_values() {
        let r = reason!("latch failed at {} after {} attempts", "base_2", 3);
        assert_eq!(r.as_str(), "latch failed at base_2 after 3 attempts");
    }

    #[test]
    fn a_long_reason_is_cut_not_lost() {
        let long = "x".repeat(500);
        let r = reason!("{long}");
        assert_eq!(r.as_str().len(), inchworm_protocol::REASON_BYTES);
    }
}
