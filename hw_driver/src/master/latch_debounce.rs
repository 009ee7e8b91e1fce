//! Debouncing a digital input on the master side: a new level is taken only
//! after it has been read the same for a number of cycles in a row.

/// A debounced digital input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Debounced {
    stable: bool,
    candidate: bool,
    count: u32,
    cycles: u32,
}

impl Debounced {
    /// An input at `level`, changing after `cycles` equal readings (at least 1).
    pub fn new(level: bool, cycles: u32) -> Debounced {
        Debounced {
            stable: level,
            candidate: level,
            count: 0,
            cycles: cycles.max(1),
        }
    }

    /// Feed one raw reading; returns the debounced level.
    pub fn update(&mut self, raw: bool) -> bool {
        if raw == self.stable {
            self.candidate = raw;
            self.count = 0;
            return self.stable;
        }
        if raw != self.candidate {
            self.candidate = raw;
            self.count = 0;
        }
        self.count += 1;
        if self.count >= self.cycles {
            self.stable = raw;
            self.count = 0;
        }
        self.stable
    }

    /// The debounced level.
    pub fn level(&self) -> bool {
        self.stable
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_level_is_taken_after_the_cycles_in_a_row() {
        let mut input = Debounced::new(false, 3);
        assert!(!input.update(true));
        assert!(!input.update(true));
        assert!(input.update(true));
    }

    #[test]
    fn a_glitch_shorter_than_the_cycles_is_ignored() {
        let mut input = Debounced::new(true, 3);
        for _ in 0..10 {
            assert!(
                input.update(false),
                "one low reading does not change the level"
            );
            assert!(input.update(true));
        }
        assert!(input.level());
        input.update(false);
        input.update(false);
        assert!(input.level());
        assert!(!input.update(false));
    }
}
