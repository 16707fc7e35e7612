//! `perimeter plan`.

use crate::Outcome;

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: std::path::PathBuf,
}

pub fn run(_args: Args) -> anyhow::Result<Outcome> {
    anyhow::bail!("not implemented yet")
}
