//! The bad-input corpus (`tests/bad_input/*.toml`): every case runs the binary on one small
//! file or command and must end with its expected exit code and message key words, within a
//! time limit (no hang), without a panic, a NaN or an infinity in what it prints, and — for
//! an input error — without creating its output folder.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest a case may run before it counts as a hang.
const TIME_LIMIT: Duration = Duration::from_secs(60);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Corpus {
    case: Vec<Case>,
}

/// One case: files to write, commands to prepare it, edits of a JSON file, the command, and
/// what it must give. `{dir}` in any string is the case's scratch folder.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    #[serde(default)]
    files: BTreeMap<String, String>,
    #[serde(default)]
    setup: Vec<Vec<String>>,
    /// Edits of JSON files the setup wrote, applied in order.
    #[serde(default)]
    edits: Vec<JsonEdit>,
    args: Vec<String>,
    exit: i32,
    contains: Vec<String>,
    /// A folder the command must not create (default `{dir}/out` for exit code 2).
    #[serde(default)]
    not_created: Option<String>,
    /// Files (written by `files` or the setup) that the command must leave as they were.
    #[serde(default)]
    unchanged: Vec<String>,
    /// Words that must not appear in stderr.
    #[serde(default)]
    lacks: Vec<String>,
}

/// Replace the value at a JSON pointer of a file written by the setup.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonEdit {
    file: String,
    pointer: String,
    value: serde_json::Value,
}

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    elapsed: Duration,
}

fn run(args: &[String], cwd: &Path) -> Outcome {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary starts");
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).ok();
        s
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).ok();
        s
    });
    let code = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status.code();
        }
        if start.elapsed() > TIME_LIMIT {
            child.kill().ok();
            child.wait().ok();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code,
        stdout: reader.join().unwrap(),
        stderr: err_reader.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

/// Whether printed text holds a NaN or an infinity as a value; text in backticks (the user's
/// input quoted back) does not count.
fn holds_non_finite(text: &str) -> bool {
    let unquoted: String = text
        .split('`')
        .enumerate()
        .filter(|(k, _)| k % 2 == 0)
        .map(|(_, part)| part)
        .collect::<Vec<_>>()
        .join(" ");
    unquoted
        .split(|c: char| !(c.is_alphanumeric() || c == '.' || c == '-' || c == '+'))
        .any(|w| {
            let w = w.trim_start_matches(['-', '+']).to_ascii_lowercase();
            w == "nan" || w == "inf" || w == "infinity"
        })
}

fn corpus_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_input");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad_input")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// Runs one case; returns what went wrong, if anything.
fn check(case: &Case) -> Result<(), String> {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_str().unwrap().to_string();
    let sub = |s: &str| s.replace("{dir}", &dir);
    for (name, text) in &case.files {
        let path = tmp.path().join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, sub(text)).unwrap();
    }
    for cmd in &case.setup {
        let args: Vec<String> = cmd.iter().map(|a| sub(a)).collect();
        let o = run(&args, tmp.path());
        if !matches!(o.code, Some(0) | Some(130)) {
            return Err(format!("setup {args:?} failed: {:?} {}", o.code, o.stderr));
        }
    }
    for e in &case.edits {
        let path = PathBuf::from(sub(&e.file));
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        *v.pointer_mut(&e.pointer)
            .ok_or_else(|| format!("no {} in {}", e.pointer, path.display()))? = e.value.clone();
        std::fs::write(&path, v.to_string()).unwrap();
    }
    let before: Vec<(String, Vec<u8>)> = case
        .unchanged
        .iter()
        .map(|f| (sub(f), std::fs::read(sub(f)).unwrap_or_default()))
        .collect();
    let args: Vec<String> = case.args.iter().map(|a| sub(a)).collect();
    let o = run(&args, tmp.path());
    let Some(code) = o.code else {
        return Err(format!("hung (killed after {:?})", o.elapsed));
    };
    if code != case.exit {
        return Err(format!(
            "exit code {code}, expected {}; stderr: {}",
            case.exit, o.stderr
        ));
    }
    if o.stderr.contains("panicked") {
        return Err(format!("panicked: {}", o.stderr));
    }
    check_messages(case, &o, &args, code)?;
    let not_created = match (&case.not_created, case.exit) {
        (Some(p), _) => Some(sub(p)),
        (None, 2) => Some(format!("{dir}/out")),
        _ => None,
    };
    if let Some(p) = not_created {
        if Path::new(&p).exists() {
            return Err(format!("left {p} behind"));
        }
    }
    for (f, bytes) in before {
        if std::fs::read(&f).unwrap_or_default() != bytes {
            return Err(format!("changed {f}"));
        }
    }
    Ok(())
}

#[test]
fn every_bad_input_gives_its_exit_code_and_message() {
    let mut failures = Vec::new();
    let mut per_file = Vec::new();
    let mut names = std::collections::HashSet::new();
    for file in corpus_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let corpus: Corpus =
            toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        per_file.push((
            file.file_name().unwrap().to_string_lossy().into_owned(),
            corpus.case.len(),
        ));
        for case in &corpus.case {
            assert!(
                names.insert(case.name.clone()),
                "duplicate case {}",
                case.name
            );
            assert!(!case.contains.is_empty(), "{}: no key words", case.name);
            if let Err(why) = check(case) {
                failures.push(format!("{}: {why}", case.name));
            }
        }
    }
    let total: usize = per_file.iter().map(|f| f.1).sum();
    println!("bad-input corpus: {total} cases {per_file:?}");
    assert!(total >= 100, "the corpus has only {total} cases");
    assert!(
        failures.is_empty(),
        "{} of {total} cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn the_non_finite_detector_sees_nan_and_inf_but_not_words_holding_them() {
    assert!(holds_non_finite("gap NaN µm"));
    assert!(holds_non_finite("x,-inf,3"));
    assert!(holds_non_finite("\"y0_m\": Infinity"));
    assert!(!holds_non_finite(
        "information: infinite loop avoided, nano-scale"
    ));
    assert!(!holds_non_finite(
        "column `y`: `inf` is not a finite number"
    ));
}

/// The messages of outcome `o` (exit `code`) of `case` run with `args`: the words it must and
/// must not hold, a refusal in one line, no non-finite value beyond what the user typed.
fn check_messages(case: &Case, o: &Outcome, args: &[String], code: i32) -> Result<(), String> {
    for word in &case.contains {
        if !o.stderr.to_lowercase().contains(&word.to_lowercase()) {
            return Err(format!("stderr lacks `{word}`: {}", o.stderr));
        }
    }
    for word in &case.lacks {
        if o.stderr.contains(word.as_str()) {
            return Err(format!("stderr holds `{word}`: {}", o.stderr));
        }
    }
    if code == 2 && o.stderr.trim().lines().count() != 1 {
        return Err(format!("a refusal in more than one line: {}", o.stderr));
    }
    // The command line echoed back in a message is the user's text, not a result.
    let mut echoed = o.stderr.clone();
    for arg in args {
        echoed = echoed.replace(arg.as_str(), " ");
    }
    if holds_non_finite(&o.stdout) || holds_non_finite(&echoed) {
        return Err(format!(
            "printed a non-finite value: {}{}",
            o.stdout, o.stderr
        ));
    }
    Ok(())
}
