//! `compare`: the optimized `f32` core against the independent `f64` reference, in lockstep on
//! the same minefield trials (the engine: `falcon_reference::lockstep`).
//!
//! The field and the agents are those of run 0 of the experiment seed
//! ([`crate::experiment::run_seeds`]), so `compare --seed S` plays the same trials as run 0 of
//! `run --seed S`.
//!
//! # JSON
//!
//! `{"config": {...}, "steps": N, "action_agreement": 1.0, "max_q_diff": 3e-7,
//! "node_count_diff_max": 0, "first_divergence": null, ...}`: the configuration, then the keys of
//! `falcon_reference::lockstep::minefield::Comparison` and its record. `first_divergence` is
//! `null` when the runs never disagreed, otherwise an object with the trial, the step (the move
//! number in the trial), both actions, both value vectors (`null` for invalid actions), the
//! reference's top-two choice margin and Q margin, and a description.

use std::fmt::Write as _;
use std::io::Write as _;

use falcon_core::Scalar;
use falcon_reference::lockstep::minefield::{self, Agent, Comparison, Spec};
use falcon_reference::lockstep::{
    CHOICE_TOLERANCE, CONFIDENCE_TOLERANCE, MATCH_TOLERANCE, Q_TOLERANCE,
};

use super::args::{OptionArgs, Reward};
use crate::agents::{
    AgentKind, CAPACITIES, DEFAULT_CAPACITY, Instantiate, ScalarKind, instantiate_minefield,
};
use crate::error::Error;
use crate::experiment::run_seeds;
use crate::report::{self, Output};

/// Arguments of `compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// The agent.
    #[arg(long, value_enum, default_value_t = AgentKind::Bq)]
    pub agent: AgentKind,
    /// The reward scheme.
    #[arg(long, value_enum, default_value_t = Reward::Delayed)]
    pub reward: Reward,
    /// Trials to run in lockstep.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 300)]
    pub trials: u32,
    /// Experiment seed (the trials of run 0 of `run --seed`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Maximum committed nodes, one of 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192.
    #[arg(long, default_value_t = DEFAULT_CAPACITY)]
    pub capacity: usize,
    /// Write the comparison as JSON to this file (`-`: standard output).
    #[arg(long, value_name = "PATH")]
    pub json: Option<Output>,
    /// Never re-synchronize the reference's nodes after a near-tie in learning.
    #[arg(long)]
    pub strict: bool,
    /// Spec options.
    #[command(flatten)]
    pub options: OptionArgs,
}

/// The lockstep run of a spec at the capacity the menu picks.
struct Lockstep<'a>(&'a Spec);

impl Instantiate for Lockstep<'_> {
    type Output = Result<Comparison, falcon_reference::lockstep::Error>;

    fn run<S: Scalar + Send + 'static, const D: usize, const A: usize, const CAP: usize>(
        self,
    ) -> Self::Output {
        // The engine compares the `f32` core; the menu is asked for `f32` only.
        minefield::run::<CAP>(self.0)
    }
}

/// `compare`: runs the lockstep comparison, prints it and writes the JSON.
pub fn compare(args: &CompareArgs) -> Result<(), Error> {
    if args.trials == 0 {
        return Err(Error::usage("trials must be at least 1"));
    }
    let mut params = args.reward.preset();
    args.options.apply(&mut params);
    let agent = match args.agent.td_rule() {
        Some(rule) => {
            params.td.rule = rule;
            Agent::Td
        }
        None if args.agent == AgentKind::R => Agent::Reactive,
        None => {
            return Err(Error::usage(format!(
                "compare runs the FALCON agents only, not {}",
                args.agent.paper_name()
            )));
        }
    };
    if let Some(o) = &args.json {
        o.check()?;
    }
    let (field_seed, agent_seed) = run_seeds(args.seed, 0);
    let spec = Spec {
        agent,
        params,
        field: falcon_tasks::minefield::Config {
            reward: args.reward.scheme(),
            ..falcon_tasks::minefield::Config::PAPER
        },
        trials: args.trials,
        field_seed,
        agent_seed,
        strict: args.strict,
    };
    let result = instantiate_minefield(ScalarKind::F32, args.capacity, Lockstep(&spec))
        .ok_or_else(|| {
            Error::usage(format!(
                "capacity {} is not compiled in; choose one of {CAPACITIES:?}",
                args.capacity
            ))
        })??;
    let mut out = report::human(&[args.json.as_ref()]);
    writeln!(
        out,
        "{}, {} reward, {} trials, seed {}, capacity {}: core (f32) against reference (f64)",
        args.agent.paper_name(),
        format!("{:?}", args.reward).to_lowercase(),
        args.trials,
        args.seed,
        args.capacity
    )?;
    write!(out, "{}", summary_text(&result))?;
    if let Some(o) = &args.json {
        let config = serde_json::json!({
            "schema_version": report::SCHEMA_VERSION,
            "version": env!("CARGO_PKG_VERSION"),
            "command_line": report::command_line(),
            "agent": args.agent,
            "trials": args.trials,
            "seed": args.seed,
            "field_seed": field_seed,
            "agent_seed": agent_seed,
            "capacity": args.capacity,
            "field": report::field_json(&spec.field),
            "params": params,
            "strict": args.strict,
            "core_scalar": "f32",
            "reference_scalar": "f64",
            "choice_tolerance": CHOICE_TOLERANCE,
            "match_tolerance": MATCH_TOLERANCE,
            "confidence_tolerance": CONFIDENCE_TOLERANCE,
            "q_tolerance": Q_TOLERANCE,
        });
        let mut doc = serde_json::to_value(&result)?;
        if let serde_json::Value::Object(map) = &mut doc {
            map.insert("config".into(), config);
        }
        o.write(format!("{}\n", serde_json::to_string_pretty(&doc)?).as_bytes())?;
    }
    Ok(())
}

/// The readable report of a comparison.
pub fn summary_text(c: &Comparison) -> String {
    let (r, action_agreement) = (&c.record, c.action_agreement);
    let mut out = String::new();
    let mut line = |label: &str, value: String| {
        let _ = writeln!(out, "  {label:<24}{value}");
    };
    line(
        "moves",
        format!(
            "{}; identical actions {:.5} ({} differ, {} of them near-ties)",
            r.steps, action_agreement, r.action_disagreements, r.action_near_ties
        ),
    );
    line("max |Q diff|", format!("{:.3e}", r.max_q_diff));
    line("max |Q_new diff|", format!("{:.3e}", r.max_q_new_diff));
    line("max |choice diff|", format!("{:.3e}", r.max_choice_diff));
    line("max |weight diff|", format!("{:.3e}", r.max_weight_diff));
    line(
        "max |confidence diff|",
        format!("{:.3e}", r.max_confidence_diff),
    );
    line("max |epsilon diff|", format!("{:.3e}", r.max_epsilon_diff));
    line(
        "nodes",
        format!(
            "core {} / reference {}; largest difference {}",
            c.core_nodes, c.reference_nodes, r.node_count_diff_max
        ),
    );
    line(
        "winner queries",
        format!(
            "{}; {} differ ({} near-ties under {CHOICE_TOLERANCE:.0e})",
            r.winner_queries, r.winner_mismatches, r.near_ties
        ),
    );
    line(
        "learning mismatches",
        format!("{} ({} near-ties)", r.learn_mismatches, r.learn_near_ties),
    );
    line(
        "node re-syncs",
        format!("{} (steps with a near-tie)", r.node_resyncs),
    );
    line(
        "weight mismatches",
        format!("{} (steps beyond tolerance)", r.weight_mismatches),
    );
    line("unexplained", format!("{}", r.unexplained));
    line("generator re-syncs", format!("{}", r.rng_resyncs));
    for (label, d) in [
        ("first divergence", &r.first_divergence),
        ("first unexplained", &r.first_unexplained),
    ] {
        match d {
            None => line(label, "none".into()),
            Some(d) => {
                line(
                    label,
                    format!(
                        "trial {}, step {}: {:?}: {}",
                        d.trial, d.step, d.kind, d.detail
                    ),
                );
                if let Some(why) = &d.near_tie {
                    line("", format!("near-tie: {why}"));
                }
                line(
                    "",
                    format!(
                        "actions core {:?} / reference {:?}; choice margin {:.3e}; value margin {}",
                        d.core_action,
                        d.reference_action,
                        d.choice_margin,
                        d.value_margin
                            .map_or_else(|| "-".to_string(), |m| format!("{m:.3e}"))
                    ),
                );
                line(
                    "",
                    format!("core values      {}", values_text(&d.core_values)),
                );
                line(
                    "",
                    format!("reference values {}", values_text(&d.reference_values)),
                );
            }
        }
    }
    out
}

fn values_text(v: &[Option<f64>]) -> String {
    let items: Vec<String> = v
        .iter()
        .map(|x| x.map_or_else(|| "-".to_string(), |x| format!("{x:.9}")))
        .collect();
    format!("[{}]", items.join(", "))
}
