//! `magbeads`: design tool for lab-on-chip filters made of self-organising magnetic beads.

mod bench_cmd;
mod bench_generate;
mod bench_stretch;
mod cell_chain_cmd;
mod cell_model;
mod cells_out;
mod cli;
mod design_cmd;
mod design_search;
mod equilibrium_cmd;
mod eta;
mod field_cmd;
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

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let result = match cli.command {
        cli::Command::Run(a) => run_cmd::run(&a),
        cli::Command::Equilibrium(a) => equilibrium_cmd::run(&a),
        cli::Command::Field(a) => field_cmd::run(&a),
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
