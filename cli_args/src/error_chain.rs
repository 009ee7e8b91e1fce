//! How a binary prints an error for people: the error, then every cause in its
//! `source()` chain that its own words do not already say (most of this workspace's
//! errors name their cause in their message and keep it as `#[source]` for programs).

/// `error` and every cause in its chain that the text so far does not already contain,
/// joined by `: `.
pub fn with_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let said = cause.to_string();
        if !text.contains(&said) {
            text = format!("{text}: {said}");
        }
        source = cause.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::with_chain;

    #[derive(Debug, thiserror::Error)]
    #[error("reading the arm")]
    struct Quiet(#[source] std::io::Error);

    #[derive(Debug, thiserror::Error)]
    #[error("reading the arm: {0}")]
    struct Saying(#[source] std::io::Error);

    #[test]
    fn a_cause_is_added_once_and_only_if_unsaid() {
        let io = || std::io::Error::other("no such file");
        assert_eq!(with_chain(&Quiet(io())), "reading the arm: no such file");
        assert_eq!(with_chain(&Saying(io())), "reading the arm: no such file");
    }
}
