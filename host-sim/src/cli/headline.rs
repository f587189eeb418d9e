//! The default job, with no subcommand: the headline experiment of the paper.

use std::path::PathBuf;

use super::args::{FieldArgs, OptionArgs, ProtocolArgs, Reward};
use super::run::{RunArgs, run};
use crate::agents::{AgentKind, DEFAULT_CAPACITY, ScalarKind};
use crate::error::Error;
use crate::task::TaskKind;

/// The default job: BQ-FALCON, delayed reward, 3000 trials x 10 runs; the JSON and the curves go
/// to `out/`.
pub fn headline() -> Result<(), Error> {
    let args = RunArgs {
        agent: AgentKind::Bq,
        reward: Reward::Delayed,
        protocol: ProtocolArgs {
            task: TaskKind::Minefield,
            eval_trials: 0,
            trials: 3000,
            runs: 10,
            seed: 1,
            block: 200,
            capacity: DEFAULT_CAPACITY,
            scalar: ScalarKind::F32,
            field: FieldArgs::default(),
            quiet: false,
        },
        options: OptionArgs::default(),
        json: Some(crate::report::Output::File(PathBuf::from(
            "out/headline.json",
        ))),
        csv: None,
        plot: Some(PathBuf::from("out/headline-success.svg")),
        save: None,
    };
    println!("Headline experiment of the paper (run `host-sim --help` for the others).");
    run(&args)?;
    println!(
        "Curves: out/headline-success.svg, out/headline-success-normalized-step.svg, \
         out/headline-success-nodes.svg; data: out/headline.json"
    );
    Ok(())
}
