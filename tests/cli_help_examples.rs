//! Every example of every `--help` runs as written: the examples of each subcommand run in
//! order in one scratch folder (with a copy of `studies/`), through `sh` as a user would type
//! them. An example that ends within the wait must end with exit code 0; a longer one (a full
//! run, a sweep, the report) is stopped by Ctrl-C after the wait and must have started without
//! an error (and stop with its own code 130, by the signal where it has no handler, or with 0
//! where it finished as the stop came).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long an example may run before it is stopped by Ctrl-C.
const WAIT: Duration = Duration::from_secs(8);
/// How long a stopped example may take to write its checkpoint and end.
const STOP_WAIT: Duration = Duration::from_secs(30);

const SUBCOMMANDS: &[&[&str]] = &[
    &["run"],
    &["sweep"],
    &["reproduce"],
    &["design"],
    &["equilibrium"],
    &["stretch"],
    &["cell-on-chain"],
    &["field"],
    &["held-chain"],
    &["scenario"],
    &["bench", "generate"],
    &["bench", "dipoles"],
    &["bench", "stretch"],
];

fn magbeads() -> &'static str {
    env!("CARGO_BIN_EXE_magbeads")
}

/// The example lines of `magbeads SUB --help`: those after "Example" that start with
/// `magbeads`.
fn examples(sub: &[&str]) -> Vec<String> {
    let out = Command::new(magbeads())
        .args(sub)
        .arg("--help")
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let Some(at) = text.find("Example") else {
        return Vec::new();
    };
    text[at..]
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("magbeads "))
        .map(str::to_string)
        .collect()
}

/// What became of one example.
enum Ended {
    /// Ended by itself with this code.
    Code(Option<i32>),
    /// Stopped by Ctrl-C after the wait; its code then.
    Stopped(Option<i32>),
}

/// Runs `line` through `sh` in `dir`; its end and its standard error.
fn run_example(line: &str, dir: &Path) -> (Ended, String) {
    let command = format!("exec {}", line.replacen("magbeads", magbeads(), 1));
    let err_file = dir.join(".stderr");
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(&command)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stderr(std::fs::File::create(&err_file).unwrap())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let ended = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Ended::Code(status.code());
        }
        if start.elapsed() > WAIT {
            let _ = Command::new("kill")
                .args(["-INT", &child.id().to_string()])
                .status();
            let stop = Instant::now();
            let status = loop {
                if let Some(s) = child.try_wait().unwrap() {
                    break s;
                }
                if stop.elapsed() > STOP_WAIT {
                    let _ = child.kill();
                    break child.wait().unwrap();
                }
                std::thread::sleep(Duration::from_millis(50));
            };
            break Ended::Stopped(status.code());
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    (
        ended,
        std::fs::read_to_string(&err_file).unwrap_or_default(),
    )
}

/// Copies the folder `from` into `to`.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

#[test]
fn every_help_example_runs_as_written() {
    let mut failures = Vec::new();
    let mut count = 0;
    for sub in SUBCOMMANDS {
        let lines = examples(sub);
        assert!(
            !lines.is_empty(),
            "`magbeads {}` has no example",
            sub.join(" ")
        );
        let dir = tempfile::tempdir().unwrap();
        copy_dir(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("studies"),
            &dir.path().join("studies"),
        );
        for line in lines {
            count += 1;
            let (ended, stderr) = run_example(&line, dir.path());
            let error = stderr.lines().find(|l| l.starts_with("error"));
            let ok = match ended {
                Ended::Code(code) => code == Some(0),
                // Stopped: its checkpoint written (130), killed by the signal (no handler), or
                // done (0: a loaded machine let it finish just as the stop came).
                Ended::Stopped(code) => {
                    error.is_none() && matches!(code, Some(130) | Some(0) | None)
                }
            };
            if !ok {
                failures.push(format!(
                    "`{line}`: {}; {}",
                    match ended {
                        Ended::Code(c) => format!("exit code {c:?}"),
                        Ended::Stopped(c) => format!("stopped after {WAIT:?}, then code {c:?}"),
                    },
                    error.unwrap_or(stderr.lines().last().unwrap_or(""))
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {count} examples failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
