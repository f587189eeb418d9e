//! `inspect`: what a saved agent holds (`crate::persist::describe`).

use std::path::PathBuf;

use crate::error::Error;
use crate::persist;

/// `inspect`: what a snapshot holds.
#[derive(Debug, Clone, clap::Args)]
pub struct InspectArgs {
    /// The snapshot file.
    pub path: PathBuf,
    /// Print at most this many rules (all by default).
    #[arg(long)]
    pub max_rules: Option<usize>,
}

/// The `inspect` command.
pub fn inspect(args: &InspectArgs) -> Result<(), Error> {
    let text = persist::with_agent_file(&args.path, |info, agent| {
        Ok(persist::describe(&args.path, &info, agent, args.max_rules))
    })?;
    print!("{text}");
    Ok(())
}
