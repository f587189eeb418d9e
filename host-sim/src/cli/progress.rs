//! The progress bar of the commands that run experiments, and running an experiment under it.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::experiment::{self, Experiment, RunResult, RunSnapshot};
use crate::report::Timing;

/// A progress bar over `len` runs on stderr, hidden when quiet or not a terminal.
pub fn progress(len: u64, quiet: bool, label: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} runs {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(label.to_string());
    bar
}

/// Runs every run of `exp` ([`experiment::run_all_keeping`]) under a progress bar labelled
/// `label`; returns the runs, their timing and, with `keep_first`, the snapshot of run 1 after
/// its last trial.
pub fn run_with_progress(
    exp: &Experiment,
    quiet: bool,
    label: &str,
    keep_first: bool,
) -> (Vec<RunResult>, Timing, RunSnapshot) {
    let bar = progress(u64::from(exp.runs), quiet, label);
    let start = Instant::now();
    let (results, snapshot) = experiment::run_all_keeping(exp, &|| bar.inc(1), keep_first);
    bar.finish_and_clear();
    let timing = Timing::of(&results, start.elapsed().as_secs_f64());
    (results, timing, snapshot)
}
