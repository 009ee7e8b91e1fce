//! `inchworm-fuzz --seconds N`: a timed mutational fuzzing run over every
//! target (world and arm files, command, setpoint, feedback), from the corpus
//! in `fuzz/corpus/<target>/`. Inputs that panic are saved in
//! `fuzz/findings/`; the exit code is 1 if there was any. Not coverage guided
//! (stable Rust has no sanitizer coverage): mutations of a hand-made corpus.
use inchworm_fuzz::campaign::{load_corpus, run_target};
use inchworm_fuzz::targets::TARGETS;
use std::path::Path;
use std::time::Duration;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut seconds = 60.0f64;
    let mut only: Option<String> = None;
    let mut seed = 1u64;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let value = |it: &mut std::slice::Iter<String>| {
            it.next()
                .cloned()
                .unwrap_or_else(|| usage(&format!("{a} needs a value")))
        };
        match a.as_str() {
            "--seconds" => {
                seconds = value(&mut it)
                    .parse()
                    .ok()
                    .filter(|s: &f64| *s > 0.0 && *s <= 86_400.0)
                    .unwrap_or_else(|| usage("--seconds must be in (0, 86400]"))
            }
            "--target" => only = Some(value(&mut it)),
            "--seed" => {
                seed = value(&mut it)
                    .parse()
                    .unwrap_or_else(|_| usage("--seed must be an integer"))
            }
            "-h" | "--help" => usage(""),
            other => usage(&format!("unknown argument `{other}`")),
        }
    }
    let targets: Vec<_> = TARGETS
        .iter()
        .filter(|t| only.as_deref().is_none_or(|o| o == t.name))
        .collect();
    if targets.is_empty() {
        usage("--target must be one of world, arm, command, setpoint, feedback");
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let share = Duration::from_secs_f64(seconds / targets.len() as f64);
    // The loaders' own panics are findings, not noise on the terminal.
    std::panic::set_hook(Box::new(|_| {}));
    let mut found = 0;
    for (i, target) in targets.iter().enumerate() {
        let mut corpus = load_corpus(&root.join("corpus"), target.name).unwrap_or_default();
        if corpus.is_empty() {
            corpus.push((target.seed)());
        }
        let report = run_target(
            target,
            &corpus,
            share,
            seed + i as u64,
            &root.join("findings"),
        )
        .unwrap_or_else(|e| {
            eprintln!("inchworm-fuzz: cannot save a finding: {e}");
            std::process::exit(2)
        });
        println!(
            "{:<9} {:>6.1} s  {:>10} executions  corpus {:>2}  findings {}",
            report.name,
            share.as_secs_f64(),
            report.executions,
            report.corpus,
            report.findings.len()
        );
        for (path, message) in &report.findings {
            println!("  {}: {message}", path.display());
        }
        found += report.findings.len();
    }
    std::process::exit(i32::from(found > 0));
}

fn usage(problem: &str) -> ! {
    if !problem.is_empty() {
        eprintln!("inchworm-fuzz: {problem}");
    }
    eprintln!("usage: inchworm-fuzz [--seconds N (default 60)] [--target NAME] [--seed S]");
    std::process::exit(if problem.is_empty() { 0 } else { 2 })
}
