//! `reason!`: a [`Reason`](crate::Reason) formatted with values and written without
//! allocation (for the control loop), through [`FixedText::from_fmt`](crate::FixedText::from_fmt).

/// `reason!("latch failed at {}", name)` builds a [`Reason`](crate::Reason) without
/// allocating; text past its capacity is cut at a char boundary.
#[macro_export]
macro_rules! reason {
    ($($arg:tt)*) => {
        $crate::Reason::from_fmt(format_args!($($arg)*))
    };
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
        assert_eq!(r.as_str().len(), crate::REASON_BYTES);
    }
}
