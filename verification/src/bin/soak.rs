//! `soak`: random command sequences with injected faults over the real step
//! machine and kinematic backend, invariants on every tick; prints the figures.
use clap::Parser;
use inchworm_verification::soak::{Soak, SoakFigures};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(
    about = "Randomized soak of armd's step machine over the kinematic backend (in-process, simulated clock)",
    long_about = "Runs SEQUENCES random sequences of commands (steps to random bases, walks, stops, \
                  goals sent while one runs) with injected faults (latch failure, backend silence, \
                  magnet drop, refused setpoints, a new backend incarnation), checks the invariants \
                  on every tick and prints the figures. Exits 1 if any invariant was violated."
)]
struct Args {
    /// Number of sequences.
    #[arg(long, default_value_t = 1000)]
    sequences: u64,
    /// Seed of the first sequence (sequence i uses seed SEED + i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    threads: Option<usize>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1) as u64;
    let start = Instant::now();
    let per = args.sequences.div_ceil(threads);
    let workers: Vec<_> = (0..threads)
        .map(|w| {
            let first = args.seed + w * per;
            let count = per.min(args.sequences.saturating_sub(w * per));
            std::thread::spawn(move || Soak::default_presets().run(first, count))
        })
        .collect();
    let mut all = SoakFigures::default();
    for w in workers {
        all.merge(w.join().expect("a soak worker"));
    }
    print_figures(&all, start.elapsed().as_secs_f64());
    if all.violation_count() == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

fn print_figures(f: &SoakFigures, seconds: f64) {
    println!("sequences            {}", f.sequences);
    println!(
        "ticks                {} ({:.1} s of arm time)",
        f.ticks,
        f.ticks as f64 * inchworm_verification::soak::DT
    );
    println!("commands             {}", f.commands);
    println!("goals accepted       {}", f.goals_accepted);
    println!("refused by planner   {}", f.refused_by_planner);
    println!("refused at start     {}", f.refused_at_start);
    println!("faults injected      {}", f.faults.values().sum::<u64>());
    for (k, v) in &f.faults {
        println!("  {k:?}: {v}");
    }
    println!("outcomes             {}", f.outcomes.values().sum::<u64>());
    for (k, v) in &f.outcomes {
        println!("  {k}: {v}");
    }
    println!("guard trips          {}", f.guard_trips);
    println!("max tracking gap     {:.3} rad", f.max_tracking_gap);
    println!("phase changes seen   {} kinds", f.transitions.len());
    println!("invariant violations {}", f.violation_count());
    for (k, v) in &f.violations {
        println!("  {k:?}: {v}");
    }
    for v in &f.first_violations {
        println!("  first: {v}");
    }
    println!("wall time            {seconds:.1} s");
}
