//! `armctl replay DIR`: (re)writes `walk.html` in a run's folder from the
//! files the run left there, so that old runs get a page too.
use clap::Args;
use inchworm_walk_page::{write_replay_page, PageError};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A run's folder: telemetry.csv, *.hgrm and summary.json (out/demo/latest, out/latest, ...).
    dir: PathBuf,
    /// `--arm` and `--world`: the ones the run used.
    #[command(flatten)]
    setup: inchworm_cli_args::SetupArgs,
}

/// Why `armctl replay` wrote no page.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Setup(#[from] inchworm_cli_args::SetupLoadError),
    #[error("no replay page: {0}")]
    NoPage(#[source] PageError),
}

pub fn run(args: &ReplayArgs) -> Result<i32, ReplayError> {
    let (model, world) = args.setup.load()?;
    let result = write_replay_page(&args.dir, &model, &world);
    let page = page_line(&result);
    match result {
        Ok((_, warnings)) => {
            for w in warnings {
                eprintln!("armctl: warning: {w}");
            }
            println!("{}", page.line);
            Ok(0)
        }
        Err(e) => Err(ReplayError::NoPage(e)),
    }
}

/// How a written (or failed) page is reported to a person.
pub struct PageLine {
    pub written: bool,
    pub path: Option<String>,
    pub line: String,
}

/// The page's absolute path when it can be had, so that it opens from any folder.
pub fn page_line(page: &Result<(PathBuf, Vec<String>), PageError>) -> PageLine {
    match page {
        Ok((path, _)) => {
            let shown = absolute(path).display().to_string();
            PageLine {
                written: true,
                line: format!("replay page: {shown}"),
                path: Some(shown),
            }
        }
        Err(e) => PageLine {
            written: false,
            path: None,
            line: format!("no replay page: {e}"),
        },
    }
}

fn absolute(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}
