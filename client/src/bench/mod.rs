//! `armctl bench`: latency benchmarks against baselines measured in the same run.
use clap::Args;

#[derive(Debug, Args)]
pub struct BenchArgs {}

/// Runs the benchmark; returns the process exit code.
pub fn run(args: &BenchArgs) -> Result<i32, String> {
    let _ = args;
    Err("armctl bench is not implemented yet".to_string())
}
