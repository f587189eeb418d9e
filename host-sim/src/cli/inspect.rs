//! `inspect`: what a snapshot of any shape holds (`crate::persist::describe`).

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
    print!("{}", persist::inspect_file(&args.path, args.max_rules)?);
    Ok(())
}
