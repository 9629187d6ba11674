//! `magbeads` as a library: the command line (`magbeads::command_line`, which the binary
//! calls) and the few entry points the Python binding shares with it (a sweep, the stop
//! request, the initial bead positions of a run, the checkpoint of a run folder). The physics
//! is in `magbeads-core`; this crate reads the inputs, runs the studies and writes their
//! outputs.

mod bench_cmd;
mod bench_generate;
mod bench_stretch;
mod cell_chain_cmd;
mod cell_model;
mod cells_out;
mod cli;
mod design_capture;
mod design_cmd;
mod design_search;
mod equilibrium_cmd;
mod eta;
mod field_cmd;
mod held_chain_cmd;
mod input;
mod output;
mod plot;
mod progress;
mod reproduce;
mod run_cmd;
mod scenario_cmd;
mod stretch_cmd;
mod sweep;
mod vtk;

pub use cli::SweepArgs;
pub use input::InputError;
pub use run_cmd::{checkpoint_in, clear_stop, initial_positions, request_stop};
pub use sweep::{default_out as default_sweep_folder, execute as sweep, SweepEnd};

use clap::Parser;
use std::process::ExitCode;

/// The command line, or the exit code when there is nothing to run: 0 after `--help` and
/// `--version`, 2 after a usage error, which is printed as one line (clap's first paragraph)
/// and a pointer to the help, as the program's other errors are.
fn parse_args() -> Result<cli::Cli, ExitCode> {
    let e = match cli::Cli::try_parse() {
        Ok(cli) => return Ok(cli),
        Err(e) => e,
    };
    if !e.use_stderr() {
        let _ = e.print();
        return Err(ExitCode::SUCCESS);
    }
    let text = e.render().to_string();
    let first: Vec<&str> = (text.lines())
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let command: Vec<String> = std::env::args()
        .skip(1)
        .take_while(|a| !a.starts_with('-'))
        .take(2)
        .collect();
    let help = ["magbeads"]
        .into_iter()
        .chain(command.iter().map(String::as_str))
        .collect::<Vec<_>>()
        .join(" ");
    eprintln!("{} (see `{help} --help`)", first.join(" "));
    Err(ExitCode::from(2))
}

/// Parses the command line, runs its command and returns the exit code: 0 on success, 1 when
/// a computation failed, 2 for bad input (usage, file, key).
pub fn command_line() -> ExitCode {
    let cli = match parse_args() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    let result = match cli.command {
        cli::Command::Run(a) => run_cmd::run(&a),
        cli::Command::Equilibrium(a) => equilibrium_cmd::run(&a),
        cli::Command::Field(a) => field_cmd::run(&a),
        cli::Command::HeldChain(a) => held_chain_cmd::run(&a),
        cli::Command::Scenario(a) => scenario_cmd::run(&a),
        cli::Command::Stretch(a) => stretch_cmd::run(&a),
        cli::Command::Sweep(a) => sweep::run(&a),
        cli::Command::Reproduce(a) => reproduce::run(&a),
        cli::Command::Design(a) => design_cmd::run(&a),
        cli::Command::CellOnChain(a) => cell_chain_cmd::run(&a),
        cli::Command::Bench(cli::BenchCommand::Dipoles(a)) => bench_cmd::run(&a),
        cli::Command::Bench(cli::BenchCommand::Generate(a)) => bench_generate::run(&a),
        cli::Command::Bench(cli::BenchCommand::Stretch(a)) => bench_stretch::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if e.downcast_ref::<input::InputError>().is_some() {
                2
            } else {
                1
            };
            eprintln!("error: {e:#}");
            ExitCode::from(code)
        }
    }
}
