//! `magbeads scenario`: print the commented default, or validate a file (or the default) with
//! its `--set` edits, including the resource limits of a run and of the equilibrium study.

use crate::cli::ScenarioCmdArgs;
use crate::input::{bad, load_scenario_from};
use magbeads_core::scenario::limits::memory_limit_bytes;
use magbeads_core::scenario::DEFAULT_TOML;

/// Runs the subcommand.
pub fn run(a: &ScenarioCmdArgs) -> anyhow::Result<()> {
    if a.print_default {
        print!("{DEFAULT_TOML}");
        return Ok(());
    }
    if a.check.is_none() && a.set.is_empty() {
        return Err(bad(
            "give --print-default, --check FILE, or --set KEY=VALUE (checks the edited default)",
        ));
    }
    let s = load_scenario_from(a.check.as_deref(), &a.set)?;
    let limit = |(key, msg): (String, String)| bad(format!("{key}: {msg}"));
    let estimate = if s.run.positions_csv.is_empty() {
        Some(
            s.check_run_limits(None, memory_limit_bytes())
                .map_err(limit)?,
        )
    } else {
        None
    };
    let curves = s.equilibrium.susceptibilities.len() * s.equilibrium.bias_t.len();
    s.check_equilibrium_limits(curves).map_err(limit)?;
    let name = match &a.check {
        Some(p) => p.display().to_string(),
        None => "built-in default scenario".into(),
    };
    eprintln!("{name}: ok");
    if let Some(e) = estimate {
        eprintln!(
            "a run: {} beads, at most {:.0} frames, at least {:.3e} steps, peak memory about {:.0} MB",
            e.beads,
            e.frames,
            e.min_steps,
            e.memory_bytes / 1e6
        );
    }
    print!("{}", s.to_toml());
    Ok(())
}
