//! The `paper` command (filled in below).

use crate::cli::{CliError, PaperArgs};

/// Runs every agent in both reward settings and writes the report.
pub fn paper(_args: &PaperArgs) -> Result<(), CliError> {
    Err(CliError("not yet".into()))
}
