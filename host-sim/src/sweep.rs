//! The work of `capacity-sweep`: how a capped network learns, from 16 committed nodes to
//! unconstrained.
//!
//! For every capacity of [`SWEEP_CAPACITIES`] (16, 32, 64, 128, 256 and 8192, which the
//! paper's protocol never fills) and both scalars, the sweep runs the experiment of `run`
//! (BQ-FALCON with delayed reward by default) and reports the success of the final block (mean
//! over runs and range), the committed nodes at the end, and the mean number of evictions,
//! merges and dropped patterns per run. It writes a Markdown table (`--out`, default
//! `out/capacity-sweep.md`) and the same numbers as JSON beside it (`.json`), and prints the
//! table.
//!
//! ```text
//! host-sim capacity-sweep                                 # BQ, delayed reward, 3000 x 10
//! host-sim capacity-sweep --capacity-policy confidence    # the original lowest-confidence eviction
//! host-sim capacity-sweep --agent q --capacities 64,128 --scalars f32
//! ```
//!
//! The sweep's numbers, and the variants of the capacity policy that were measured before
//! `falcon_core::CapacityPolicy::EvictRedundant` became the default, are in `docs/capacity.md`.

use std::fmt::Write as _;

use crate::agents::ScalarKind;
use crate::experiment::{self, RunResult, Spread};

/// The capacities of the sweep: 16 to 256, and 8192, which the paper's protocol never fills.
pub const SWEEP_CAPACITIES: [usize; 6] = [16, 32, 64, 128, 256, 8192];

/// One cell of the sweep: a capacity and a scalar.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SweepRow {
    /// The number type.
    pub scalar: ScalarKind,
    /// The capacity.
    pub capacity: usize,
    /// Whether no run filled the network (the capacity policy never acted).
    pub never_full: bool,
    /// First trial of the final block.
    pub first_trial: u32,
    /// Last trial of the final block.
    pub last_trial: u32,
    /// Success rate of the final block across runs.
    pub success: Spread,
    /// Committed nodes at the end, across runs.
    pub nodes: Spread,
    /// Evictions per run (mean).
    pub evictions: f64,
    /// Patterns merged into a node per run (mean).
    pub merges: f64,
    /// Patterns dropped per run (mean).
    pub drops: f64,
    /// Thread time per sense-act-learn step, in microseconds.
    pub us_per_step: f64,
}

impl SweepRow {
    /// The row of one experiment's runs.
    pub fn of(
        scalar: ScalarKind,
        capacity: usize,
        results: &[RunResult],
        us_per_step: f64,
    ) -> Option<Self> {
        let last: Vec<_> = results.iter().filter_map(|r| r.blocks.last()).collect();
        let first = last.first()?;
        let mean = |f: &dyn Fn(&experiment::BlockStats) -> f64| {
            last.iter().map(|b| f(b)).sum::<f64>() / last.len() as f64
        };
        Some(Self {
            scalar,
            capacity,
            never_full: results
                .iter()
                .flat_map(|r| &r.blocks)
                .all(|b| b.learner.nodes < capacity),
            first_trial: first.first_trial,
            last_trial: first.last_trial,
            success: Spread::of(last.iter().map(|b| b.success))?,
            nodes: Spread::of(last.iter().map(|b| b.learner.nodes as f64))?,
            evictions: mean(&|b| f64::from(b.learner.evictions)),
            merges: mean(&|b| f64::from(b.learner.merges)),
            drops: mean(&|b| f64::from(b.learner.drops)),
            us_per_step,
        })
    }

    fn capacity_label(&self) -> String {
        if self.never_full {
            format!("unconstrained ({})", self.capacity)
        } else {
            self.capacity.to_string()
        }
    }
}

/// The Markdown table of the rows.
pub fn table(rows: &[SweepRow]) -> String {
    let mut out = String::new();
    let trials = rows.first().map_or_else(String::new, |r| {
        format!(" {}-{}", r.first_trial, r.last_trial)
    });
    let _ = writeln!(
        out,
        "| scalar | capacity | success{trials} | range | nodes [min-max] | evictions | merges | drops | µs/step |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {:.1}% | {:.1}-{:.1} | {:.1} [{:.0}-{:.0}] | {:.0} | {:.0} | {:.0} | {:.1} |",
            match r.scalar {
                ScalarKind::F32 => "f32",
                ScalarKind::Fixed => "fixed",
            },
            r.capacity_label(),
            100.0 * r.success.mean,
            100.0 * r.success.min,
            100.0 * r.success.max,
            r.nodes.mean,
            r.nodes.min,
            r.nodes.max,
            r.evictions,
            r.merges,
            r.drops,
            r.us_per_step,
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::BlockStats;

    fn run(success: f64, nodes: usize, evictions: u32) -> RunResult {
        let mut b = BlockStats {
            first_trial: 1,
            last_trial: 10,
            success,
            ..BlockStats::default()
        };
        b.learner.nodes = nodes;
        b.learner.evictions = evictions;
        RunResult {
            run: 0,
            seed: 0,
            blocks: vec![b],
            steps: 100,
            seconds: 0.1,
            eval: None,
        }
    }

    #[test]
    fn rows_and_table() {
        let results = [run(0.5, 16, 10), run(1.0, 16, 30)];
        let row = SweepRow::of(ScalarKind::F32, 16, &results, 1.0).unwrap();
        assert_eq!(row.success.mean, 0.75);
        assert_eq!((row.success.min, row.success.max), (0.5, 1.0));
        assert_eq!(row.evictions, 20.0);
        assert!(!row.never_full);
        let free = SweepRow::of(ScalarKind::Fixed, 8192, &results, 1.0).unwrap();
        assert!(free.never_full);
        let t = table(&[row, free]);
        assert!(t.contains("| f32 | 16 | 75.0% | 50.0-100.0 |"), "{t}");
        assert!(t.contains("| fixed | unconstrained (8192) |"), "{t}");
        assert!(SweepRow::of(ScalarKind::F32, 16, &[], 1.0).is_none());
    }
}
