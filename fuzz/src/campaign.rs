//! A timed fuzzing run over every target: start from the corpus, mutate,
//! run, and save every input that panics into `findings/`.
use crate::mutate::mutate;
use crate::targets::Target;
use fastrand::Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What one target's run did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TargetReport {
    pub name: &'static str,
    pub corpus: usize,
    pub executions: u64,
    /// Saved inputs that panicked, with the panic message.
    pub findings: Vec<(PathBuf, String)>,
}

/// The corpus of `target`: every file in `<corpus>/<target>/`.
pub fn load_corpus(corpus: &Path, target: &str) -> std::io::Result<Vec<Vec<u8>>> {
    let dir = corpus.join(target);
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    entries.sort();
    entries.iter().map(std::fs::read).collect()
}

/// Runs `target` for `duration` from `corpus`; panicking inputs go into `findings_dir`.
pub fn run_target(
    target: &Target,
    corpus: &[Vec<u8>],
    duration: Duration,
    seed: u64,
    findings_dir: &Path,
) -> std::io::Result<TargetReport> {
    let mut rng = Rng::with_seed(seed);
    let mut report = TargetReport {
        name: target.name,
        corpus: corpus.len(),
        executions: 0,
        findings: Vec::new(),
    };
    let empty = [Vec::new()];
    let corpus = if corpus.is_empty() {
        &empty[..]
    } else {
        corpus
    };
    let started = Instant::now();
    while started.elapsed() < duration {
        let base = &corpus[rng.usize(..corpus.len())];
        let other = &corpus[rng.usize(..corpus.len())];
        let input = mutate(&mut rng, base, other);
        report.executions += 1;
        if let Err(panic) = catch_unwind(AssertUnwindSafe(|| (target.run)(&input))) {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic without a message".into());
            std::fs::create_dir_all(findings_dir)?;
            let path =
                findings_dir.join(format!("{}-{:016x}.bin", target.name, fingerprint(&input)));
            std::fs::write(&path, &input)?;
            if report.findings.iter().all(|(_, m)| *m != message) {
                report.findings.push((path, message));
            }
        }
    }
    Ok(report)
}

/// FNV-1a of the input, to name a finding's file.
fn fingerprint(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x100_0000_01b3)
    })
}
