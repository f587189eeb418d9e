//! `bench`: the core's step against the reference and a roofline (`crate::bench`).

use std::io::Write as _;

use serde_json::json;

use crate::bench::measure;
use crate::error::Error;
use crate::report::{self, Output};
use crate::task::{TaskKind, TaskSpec};
use falcon_tasks::minefield::Config as FieldConfig;

/// Options of `bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// The task whose shape and states the network is grown on.
    #[arg(long, value_enum, default_value_t = TaskKind::Minefield)]
    pub task: TaskKind,
    /// Committed nodes of the benchmarked network (at most 2048).
    #[arg(long, default_value_t = 256)]
    pub nodes: usize,
    /// State vigilance of the grown network (default: the preset's 0.2; a continuous task's
    /// network needs a finer one to grow, e.g. 0.9 on CartPole).
    #[arg(long, default_value_t = 0.2)]
    pub vigilance: f32,
    /// Timed steps of the core (the reference gets a tenth, at least one batch).
    #[arg(
        long,
        allow_negative_numbers = true,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..),
        default_value_t = 20_000
    )]
    pub steps: usize,
    /// Seed of the growing run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the results as JSON to this file (`-`: standard output).
    #[arg(long, value_name = "PATH")]
    pub json: Option<Output>,
}

/// The `bench` command.
pub fn bench(args: &BenchArgs) -> Result<(), Error> {
    if let Some(o) = &args.json {
        o.check()?;
    }
    let spec = TaskSpec::of(args.task, FieldConfig::default().reward);
    let r = measure(&spec, args.nodes, args.vigilance, args.steps, args.seed)?;
    let speedup = r.reference_ns_per_step / r.core_ns_per_step;
    let ratio = r.core_ns_per_step / r.roofline_ns_per_step;
    let mut out = report::human(&[args.json.as_ref()]);
    writeln!(
        out,
        "network of {} committed nodes (BQ-FALCON, f32, state vigilance {}, grown on {})",
        r.nodes,
        args.vigilance,
        args.task.name()
    )?;
    writeln!(out, "  core step        {:>10.0} ns", r.core_ns_per_step)?;
    writeln!(
        out,
        "  reference step   {:>10.0} ns   (core is {speedup:.1}x faster)",
        r.reference_ns_per_step
    )?;
    writeln!(
        out,
        "  roofline pass    {:>10.0} ns   (core step = {ratio:.2} roofline passes)",
        r.roofline_ns_per_step
    )?;
    writeln!(
        out,
        "  task step        {:>10.0} ns   (included in both step times)",
        r.env_ns_per_step
    )?;
    if let Some(o) = &args.json {
        let doc = json!({
            "schema_version": report::SCHEMA_VERSION,
            "version": env!("CARGO_PKG_VERSION"),
            "command_line": report::command_line(),
            "task": args.task,
            "vigilance": args.vigilance,
            "seed": args.seed,
            "steps": args.steps,
            "nodes": r.nodes,
            "core_ns_per_step": r.core_ns_per_step,
            "reference_ns_per_step": r.reference_ns_per_step,
            "roofline_ns_per_step": r.roofline_ns_per_step,
            "env_ns_per_step": r.env_ns_per_step,
            "speedup_vs_reference": speedup,
            "ratio_to_roofline": ratio,
        });
        o.write(format!("{}\n", serde_json::to_string_pretty(&doc)?).as_bytes())?;
    }
    Ok(())
}
