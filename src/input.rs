//! Reading user input: scenarios, lists and ranges. Every failure is an [`InputError`]
//! (exit code 2) whose message names the file or option, the key and the problem.

use crate::cli::ScenarioArgs;
use magbeads_core::scenario::{self, Scenario, DEFAULT_TOML};
use magbeads_core::DVec3;
use std::path::Path;

/// Bad user input: the program ends with exit code 2 and this one-line message.
#[derive(Debug)]
pub struct InputError(pub String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// Shorthand for an input error.
pub fn bad(msg: impl Into<String>) -> anyhow::Error {
    InputError(msg.into()).into()
}

/// Loads the scenario named by `args` (or the built-in default) with its `--set` overrides.
pub fn load_scenario(args: &ScenarioArgs) -> anyhow::Result<Scenario> {
    load_scenario_from(args.scenario.as_deref(), &args.set)
}

/// Loads a scenario file (or the built-in default when `None`) with `overrides`.
pub fn load_scenario_from(path: Option<&Path>, overrides: &[String]) -> anyhow::Result<Scenario> {
    let (text, origin) = match path {
        Some(p) => (read_text(p)?, p.display().to_string()),
        None => (
            DEFAULT_TOML.to_string(),
            "built-in default scenario".to_string(),
        ),
    };
    scenario::load(&text, &origin, overrides).map_err(|e| bad(e.to_string()))
}

/// Parses a comma-separated list of numbers; `what` names the option in errors.
pub fn parse_list(s: &str, what: &str) -> anyhow::Result<Vec<f64>> {
    s.split(',')
        .map(|t| {
            let t = t.trim();
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("{what}: `{t}` is not a finite number")))
        })
        .collect()
}

/// Parses `START:STOP:STEP` (inclusive of STOP within 1e-9·STEP) or a comma list.
pub fn parse_range_or_list(s: &str, what: &str) -> anyhow::Result<Vec<f64>> {
    if !s.contains(':') {
        return parse_list(s, what);
    }
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        return Err(bad(format!("{what}: expected START:STOP:STEP, got `{s}`")));
    }
    let v = parse_list(&parts.join(","), what)?;
    let (start, stop, step) = (v[0], v[1], v[2]);
    if step <= 0.0 || stop < start {
        return Err(bad(format!(
            "{what}: need STEP > 0 and STOP >= START, got `{s}`"
        )));
    }
    let n = ((stop - start) / step + 1e-9).floor() as usize;
    if n > 100_000 {
        return Err(bad(format!("{what}: `{s}` gives more than 100000 values")));
    }
    Ok(magbeads_core::numbers::grid(start, step, n))
}

/// Parses `X,Y,Z` into three finite numbers.
pub fn parse_point(s: &str, what: &str) -> anyhow::Result<[f64; 3]> {
    let v = parse_list(s, what)?;
    <[f64; 3]>::try_from(v).map_err(|_| bad(format!("{what}: expected X,Y,Z, got `{s}`")))
}

/// Rows of numbers read from a CSV file, with the 1-based line each came from.
pub struct CsvRows {
    /// Line of each row in the file.
    pub lines: Vec<usize>,
    /// The requested columns of each row, in the requested order.
    pub rows: Vec<Vec<f64>>,
}

/// Reads a text file, without a leading byte-order mark.
pub fn read_text(path: &Path) -> anyhow::Result<String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("{}: cannot read: {e}", path.display())))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// Reads the numeric columns `names` (in that order) of a CSV file with a header row, with the
/// line of each row; other columns are ignored. Every failure names the file, the line and the
/// column; a file with a header but no rows is an error too.
pub fn read_csv(path: &Path, names: &[&str]) -> anyhow::Result<CsvRows> {
    let name = path.display();
    let text = read_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<String> = match lines.next() {
        Some((_, h)) => h.split(',').map(|c| c.trim().to_lowercase()).collect(),
        None => {
            return Err(bad(format!(
                "{name}: empty file, expected a header `{}`",
                names.join(",")
            )))
        }
    };
    let idx: Vec<usize> = names
        .iter()
        .map(|c| {
            header.iter().position(|h| h == c).ok_or_else(|| {
                bad(format!(
                    "{name}:1: missing column `{c}` (header must contain {})",
                    names.join(",")
                ))
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let mut rows = Vec::new();
    let mut numbers = Vec::new();
    for (n, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let row = idx
            .iter()
            .zip(names)
            .map(|(&i, col)| {
                let cell = cells.get(i).copied().unwrap_or("");
                cell.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        bad(format!(
                            "{name}:{}: column `{col}`: `{cell}` is not a finite number",
                            n + 1
                        ))
                    })
            })
            .collect::<anyhow::Result<Vec<f64>>>()?;
        rows.push(row);
        numbers.push(n + 1);
    }
    if rows.is_empty() {
        return Err(bad(format!(
            "{name}: a header but no data rows (expected rows of {})",
            names.join(",")
        )));
    }
    Ok(CsvRows {
        lines: numbers,
        rows,
    })
}

/// The first pair of rows of `csv` whose points (the first three columns) lie nearer than
/// `distance`, as an error naming the file, both lines and the distance; `what` names the
/// points ("beads", "dipoles") and `limit` says where the distance comes from.
pub fn refuse_close_pairs(
    path: &Path,
    csv: &CsvRows,
    distance: f64,
    what: &str,
    limit: &str,
) -> anyhow::Result<()> {
    let points = points_of(csv);
    match magbeads_core::dynamics::neighbors::closest_pair_within(&points, distance) {
        Some((i, j, d)) => Err(bad(format!(
            "{}: {what} on lines {} and {} {} ({d:e} m apart; {limit})",
            path.display(),
            csv.lines[i],
            csv.lines[j],
            if d == 0.0 { "coincide" } else { "overlap" },
        ))),
        None => Ok(()),
    }
}

/// Points (m) of CSV rows whose first three columns are x, y, z.
pub fn points_of(csv: &CsvRows) -> Vec<DVec3> {
    csv.rows
        .iter()
        .map(|r| DVec3::new(r[0], r[1], r[2]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A CSV cell as files hold them: numbers, special values, text, blanks.
    fn cell() -> impl Strategy<Value = String> {
        prop_oneof![
            any::<f64>().prop_map(|v| format!("{v:e}")),
            (-1e-3f64..1e-3).prop_map(|v| v.to_string()),
            Just("nan".to_string()),
            Just("inf".to_string()),
            Just(String::new()),
            "[a-z ]{0,6}",
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 300,
            rng_seed: proptest::test_runner::RngSeed::Fixed(20_121_201),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn random_csv_files_give_finite_rows_or_an_error_naming_the_file(
            header in prop_oneof![Just("x,y,z".to_string()), Just("\u{feff}x,y,z".to_string()),
                Just("z,x,id,y".to_string()), Just("x,y".to_string()), "[a-z,]{0,10}"],
            rows in proptest::collection::vec(proptest::collection::vec(cell(), 0..5), 0..6),
            tail in "\\PC{0,20}",
        ) {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("p.csv");
            let mut text = header.clone();
            text.push('\n');
            for r in &rows {
                text.push_str(&r.join(","));
                text.push('\n');
            }
            text.push_str(&tail);
            std::fs::write(&path, &text).unwrap();
            match read_csv(&path, &["x", "y", "z"]) {
                Ok(csv) => {
                    prop_assert!(!csv.rows.is_empty());
                    prop_assert_eq!(csv.rows.len(), csv.lines.len());
                    for r in &csv.rows {
                        prop_assert_eq!(r.len(), 3);
                        prop_assert!(r.iter().all(|v| v.is_finite()));
                    }
                    let _ = refuse_close_pairs(&path, &csv, 2e-6, "beads", "test");
                }
                Err(e) => {
                    let msg = format!("{e:#}");
                    prop_assert!(msg.contains("p.csv"), "{}", msg);
                    prop_assert!(!msg.contains('\n'), "{}", msg);
                    prop_assert!(e.downcast_ref::<InputError>().is_some());
                }
            }
        }
    }

    #[test]
    fn a_byte_order_mark_and_line_numbers_are_handled() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        std::fs::write(&path, "\u{feff}x,y,z\n\n1,2,3\n4,5,6\n").unwrap();
        let csv = read_csv(&path, &["x", "y", "z"]).unwrap();
        assert_eq!(csv.lines, vec![3, 4]);
        assert_eq!(csv.rows[1], vec![4.0, 5.0, 6.0]);
    }

    #[test]
    fn ranges_include_their_end() {
        let v = parse_range_or_list("0:1:0.25", "--bias").unwrap();
        assert_eq!(v, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(parse_range_or_list("0:1:0.05", "--bias").unwrap().len(), 21);
        assert_eq!(
            parse_range_or_list("0.2, 0.4", "--chi").unwrap(),
            vec![0.2, 0.4]
        );
        assert!(parse_range_or_list("1:0:0.1", "--bias").is_err());
        assert!(parse_range_or_list("a,b", "--chi").is_err());
        assert!(parse_point("1,2", "--point").is_err());
    }
}
