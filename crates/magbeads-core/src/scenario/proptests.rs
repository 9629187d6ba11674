//! Property tests of the scenario loader: random `--set` edits of every key and random text
//! never panic (a fixed seed, so that CI sees the same cases every run); the loader gives either a scenario that validates, fits or refuses the limits
//! and round-trips through its TOML, or one error line that names a key.

use super::{load, Scenario, DEFAULT_TOML};
use proptest::prelude::*;

/// Every leaf key of the resolved default scenario, dotted as `--set` takes it.
fn leaf_keys() -> Vec<String> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            toml::Value::Array(a) if a.iter().all(|x| x.is_table()) && !a.is_empty() => {
                for (i, x) in a.iter().enumerate() {
                    walk(&format!("{prefix}[{i}]"), x, out);
                }
            }
            _ => out.push(prefix.to_string()),
        }
    }
    let v: toml::Value = toml::from_str(&Scenario::default().to_toml()).unwrap();
    let mut out = Vec::new();
    walk("", &v, &mut out);
    out
}

/// A value as a user might type it after `KEY=`.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:e}")),
        (-1e3f64..1e3).prop_map(|v| v.to_string()),
        (1e-9f64..1e-3).prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<bool>().prop_map(|v| v.to_string()),
        "[a-z_]{0,12}",
        proptest::collection::vec(-2.0f64..2.0, 0..5).prop_map(|v| format!("{v:?}")),
        "\\PC{0,16}",
    ]
}

/// Checks what `load` gave.
fn judge(result: Result<Scenario, super::ScenarioError>) -> Result<(), TestCaseError> {
    match result {
        Ok(s) => {
            prop_assert!(s.validate().is_ok());
            let back = load(&s.to_toml(), "resolved", &[]);
            prop_assert_eq!(back.as_ref().ok(), Some(&s));
            // The limits decide without panicking, whatever the values.
            let _ = s.check_run_limits(None, 1e10);
            let _ = s.check_equilibrium_limits(15);
        }
        Err(e) => {
            prop_assert!(!e.key.is_empty(), "no key in {e}");
            prop_assert!(!e.message.is_empty());
            prop_assert!(!e.to_string().contains('\n'), "more than one line: {e}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 400,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_121_201),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_set_edits_give_a_scenario_or_an_error_naming_a_key(
        picks in proptest::collection::vec((any::<proptest::sample::Index>(), value()), 1..4)
    ) {
        let keys = leaf_keys();
        let overrides: Vec<String> = picks
            .iter()
            .map(|(i, v)| format!("{}={v}", keys[i.index(keys.len())]))
            .collect();
        judge(load(DEFAULT_TOML, "default.toml", &overrides))?;
    }

    #[test]
    fn random_text_gives_a_scenario_or_an_error_naming_a_key(text in "\\PC{0,200}") {
        judge(load(&text, "random.toml", &[]))?;
    }

    #[test]
    fn random_lines_of_keys_give_a_scenario_or_an_error_naming_a_key(
        picks in proptest::collection::vec((any::<proptest::sample::Index>(), value()), 1..4)
    ) {
        // Top-level tables written as `[table]` + `key = value`, as a user edits a file.
        let keys = leaf_keys();
        let mut text = String::new();
        for (i, v) in &picks {
            let key = &keys[i.index(keys.len())];
            if key.contains('[') {
                continue;
            }
            match key.rsplit_once('.') {
                Some((table, leaf)) => text.push_str(&format!("[{table}]\n{leaf} = {v}\n")),
                None => text.push_str(&format!("{key} = {v}\n")),
            }
        }
        judge(load(&text, "edited.toml", &[]))?;
    }
}

#[test]
fn every_leaf_key_is_found() {
    let keys = leaf_keys();
    assert!(keys.contains(&"beads.radius_m".to_string()));
    assert!(keys.contains(&"magnet.sheets[1].pole_density_T".to_string()));
    assert!(keys.contains(&"run.phases[1].bias_T".to_string()));
    assert!(keys.len() > 50, "{}", keys.len());
}
