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
//! host-sim capacity-sweep --capacity-policy confidence    # the spec's eviction
//! host-sim capacity-sweep --agent q --capacities 64,128 --scalars f32
//! ```
//!
//! # Why the capacity policy is what it is
//!
//! An unconstrained TD-FALCON network keeps growing with delayed reward (660-980 nodes at trial
//! 3000, spec §12). The lowest-confidence eviction of spec §8 does not let a capped network keep
//! learning: BQ-FALCON ends at 65% success at capacity 64 and 81% at 128, against 96%
//! unconstrained. The capacity policy acts only when the network is full, so none of the
//! variants below changes an unconstrained run.
//!
//! What goes wrong, traced on single runs at capacity 64: about 50 of the 64 nodes hold values
//! below 0.2 and only 2 to 6 hold values above 0.8, although every block creates 40 to 50 new
//! nodes of value about 0.91 (the target step). Those are what gets evicted: a new node starts
//! at confidence 0.5, below the nodes that many resonances have reinforced, and a new point node
//! rarely wins the competition against the general boxes around it, so it is not reinforced
//! before the next eviction takes it (70% of the evicted nodes never resonated). Evicting by
//! recency is worse (a fresh node is the most recent), and so are other decays. Dropping the
//! pattern (the reference code) keeps what the network knew at trial 300 and reaches 82%.
//!
//! Merging instead of evicting keeps knowledge but generalizes it, and the first-component
//! readout (min Q) makes every merge pessimistic. Merging the closest pair of compatible nodes
//! by fuzzy AND, or the pattern into its first compatible node in search order, reaches 82-84% at
//! capacity 64 on average but collapses in some runs (13% in the last block): high-value nodes
//! merge with lower ones until no node holds a value above 0.6, nodes lose their bearing (the
//! one-hot part of the state goes to zero under fuzzy AND of two bearings), and the agent times
//! out. Merging a pattern into a node of lower value loses the pattern's value entirely.
//!
//! What works is to give up the knowledge that is coded twice: evict one node of the closest
//! compatible pair, whose twin still covers nearly the same states with the same action and a
//! value within the reward vigilance, and merge the pattern into its closest compatible node
//! only when that loses nothing (the node's value is at least the pattern's). That is
//! `falcon_core::CapacityPolicy::EvictRedundant`, the default (see `falcon_core::network` for
//! the algorithm and its cost).
//!
//! The measurements (BQ-FALCON, delayed reward, 3000 trials x 10 runs for each of the seeds 1,
//! 2 and 3 unless noted, success in trials 2801-3000: mean of the three seeds, and the worst
//! single run of the 30; evictions, merges per run; `f32`):
//!
//! | variant | capacity 64 | worst run | capacity 128 | worst run |
//! |---|---|---|---|---|
//! | lowest confidence, ties least recently used (spec §8, `EvictLowestConfidence`) | 64.9% | 31.5% | 77.4% | 53.5% |
//! | least recently used | 56.7% | 34.5% | 69.8% | 39.5% |
//! | lowest confidence, confidence decay 0.005 per step | 52.3% | 23.0% | 69.3% | 48.0% |
//! | lowest confidence, confidence decay 0.00005 per step | 75.8% | 51.5% | 84.6% | 67.5% |
//! | lowest confidence, sparing nodes used in the last 200 steps | 55.3% | 23.5% | 73.0% | 52.0% |
//! | lowest confidence, sparing nodes used in the last 1000 steps | 63.2% | 23.0% | 72.7% | 47.0% |
//! | drop the pattern (`RefuseToLearn`, the reference code) | 81.6% | 57.0% | 87.3% | 69.0% |
//! | merge the pattern into its first compatible node in search order | 75.8% | 7.5% | 80.9% | 63.0% |
//! | merge the closest compatible pair by fuzzy AND; the pattern takes the freed slot | 83.9% | 13.0% | 93.7% | 82.5% |
//! | merge the closest of: a compatible pair, or the pattern and a node | 87.5% | 40.5% | 95.1% | 79.5% |
//! | the same, the pattern merged only into a node of value ≥ its own | 86.3% | 52.0% | 94.2% | 83.5% |
//! | evict the less confident node of the closest compatible pair | 89.3% | 43.0% | 95.4% | 90.0% |
//! | that, or merge the pattern into its closest compatible node if closer | 91.1% | 76.5% | 94.5% | 81.0% |
//! | that, merging only into a node of value ≥ the pattern's: **`EvictRedundant`** | 93.0% | 83.0% | 94.7% | 82.5% |
//!
//! Unconstrained, the same protocol gives 96%. These were measured on 2026-12-14; the next day
//! the state norm was made to sum in the same order as the overlap (`falcon_core::Scalar`), which
//! changes trajectories slightly. Remeasured after it with seed 1 (10 runs), `EvictRedundant`
//! gives 89.2% at capacity 64 and 94.0% at 128 with `f32`, 92.4% and 95.9% with `fixed`.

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
            blocks: vec![b],
            steps: 100,
            seconds: 0.1,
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
