//! `magbeads`: design tool for lab-on-chip filters made of self-organising magnetic beads.

use std::process::ExitCode;

fn main() -> ExitCode {
    magbeads::command_line()
}
