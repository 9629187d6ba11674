//! `magbeads scenario`: print the commented default, or validate a file.

use crate::cli::ScenarioCmdArgs;
use crate::input::load_scenario_from;
use magbeads_core::scenario::DEFAULT_TOML;

/// Runs the subcommand.
pub fn run(a: &ScenarioCmdArgs) -> anyhow::Result<()> {
    if a.print_default {
        print!("{DEFAULT_TOML}");
        return Ok(());
    }
    if let Some(path) = &a.check {
        let s = load_scenario_from(Some(path), &a.set)?;
        eprintln!("{}: ok", path.display());
        print!("{}", s.to_toml());
    }
    Ok(())
}
