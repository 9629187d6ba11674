//! Parsing: `--set` overrides on the TOML tree, deserialisation with the failing key's path,
//! validation, and one-line errors that name the origin, the line, the key and the problem.

use super::Scenario;

/// A scenario that cannot be used: where it came from, where in it, which key, and what is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{origin}{}: {key}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ScenarioError {
    /// File name, `built-in default scenario`, or the `--set KEY=VALUE` that caused it.
    pub origin: String,
    /// 1-based line in the file, when known.
    pub line: Option<usize>,
    /// Dotted key, e.g. `beads.radius_m` or `magnet.sheets[1].size_m`.
    pub key: String,
    /// What is wrong, on one line.
    pub message: String,
}

/// One path segment of a dotted key.
enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

/// Splits `a.b[1].c` (or `a.b.1.c`) into segments.
fn segments(key: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, rest) = part.split_once('[').unwrap_or((part, ""));
        if let Ok(i) = name.parse::<usize>() {
            out.push(Segment::Index(i));
        } else if !name.is_empty() {
            out.push(Segment::Key(name));
        }
        for idx in rest.split('[') {
            if let Ok(i) = idx.trim_end_matches(']').parse::<usize>() {
                out.push(Segment::Index(i));
            }
        }
    }
    out
}

fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Line of the value of a dotted key in `text`, if it is written there (else of its nearest parent).
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    use toml_edit::Item;
    enum Node<'a> {
        Item(&'a Item),
        Table(&'a toml_edit::Table),
    }
    let doc = toml_edit::ImDocument::parse(text.to_string()).ok()?;
    let mut span = None;
    let mut cur = Node::Item(doc.as_item());
    for seg in segments(key) {
        let next = match (&cur, seg) {
            (Node::Item(Item::ArrayOfTables(a)), Segment::Index(i)) => {
                let Some(t) = a.get(i) else { break };
                span = t.span().or(span);
                cur = Node::Table(t);
                continue;
            }
            (Node::Item(it), Segment::Key(k)) => it.get(k),
            (Node::Item(it), Segment::Index(i)) => it.get(i),
            (Node::Table(t), Segment::Key(k)) => t.get(k),
            (Node::Table(_), Segment::Index(_)) => None,
        };
        let Some(n) = next else { break };
        span = n.span().or(span);
        cur = Node::Item(n);
    }
    span.map(|s| line_of_offset(text, s.start))
}

/// Applies one `KEY=VALUE` override to the TOML tree. The value is read as TOML (number, bool,
/// array, quoted string) and, failing that, taken as a bare string.
fn apply_override(doc: &mut toml_edit::DocumentMut, assignment: &str) -> Result<String, String> {
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| "expected KEY=VALUE".to_string())?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() {
        return Err("empty key".into());
    }
    let value: toml_edit::Value = raw.parse().unwrap_or_else(|_| raw.into());
    let segs = segments(key);
    let mut item: &mut toml_edit::Item = doc.as_item_mut();
    for (n, seg) in segs.iter().enumerate() {
        let last = n + 1 == segs.len();
        item = match seg {
            Segment::Key(k) => {
                let table = item
                    .as_table_like_mut()
                    .ok_or_else(|| format!("the parent of `{k}` is not a table"))?;
                if last {
                    table.insert(k, toml_edit::Item::Value(value.clone()));
                    return Ok(key.to_string());
                }
                if table.get(k).is_none() {
                    let mut t = toml_edit::Table::new();
                    t.set_implicit(true);
                    table.insert(k, toml_edit::Item::Table(t));
                }
                table.get_mut(k).expect("just inserted")
            }
            Segment::Index(i) => match item {
                toml_edit::Item::ArrayOfTables(a) => {
                    let len = a.len();
                    let t = a
                        .get_mut(*i)
                        .ok_or_else(|| format!("index {i} out of range (there are {len})"))?;
                    if last {
                        return Err("cannot replace a whole table; set one of its keys".to_string());
                    }
                    // Re-enter through a table item.
                    let table: &mut toml_edit::Table = t;
                    return apply_rest(table, &segs[n + 1..], value, key);
                }
                toml_edit::Item::Value(toml_edit::Value::Array(arr)) => {
                    let len = arr.len();
                    if *i >= len {
                        return Err(format!("index {i} out of range (there are {len})"));
                    }
                    if !last {
                        return Err(format!(
                            "`{key}` reaches into an element of an inline array: write that array as [[tables]] in the scenario file to set keys inside its elements"
                        ));
                    }
                    arr.replace(*i, value.clone());
                    return Ok(key.to_string());
                }
                _ => return Err(
                    "not an array written in the scenario file: write the whole array there first"
                        .into(),
                ),
            },
        };
    }
    Err("nothing to set".into())
}

/// Continues an override below an element of an array of tables.
fn apply_rest(
    table: &mut toml_edit::Table,
    rest: &[Segment<'_>],
    value: toml_edit::Value,
    key: &str,
) -> Result<String, String> {
    match rest {
        [Segment::Key(k)] => {
            table.insert(k, toml_edit::Item::Value(value));
            Ok(key.to_string())
        }
        [Segment::Key(k), Segment::Index(i)] => match table.get_mut(k) {
            Some(toml_edit::Item::Value(toml_edit::Value::Array(arr))) if *i < arr.len() => {
                arr.replace(*i, value);
                Ok(key.to_string())
            }
            _ => Err(format!("no array element `{k}[{i}]`")),
        },
        _ => Err("nesting deeper than one array of tables is not supported".into()),
    }
}

/// Parses scenario `text` (from `origin`, a file name), applies the `KEY=VALUE` overrides, and
/// validates the result.
pub fn load(text: &str, origin: &str, overrides: &[String]) -> Result<Scenario, ScenarioError> {
    let mut text = text.to_string();
    let mut set_keys: Vec<(String, String)> = Vec::new();
    if !overrides.is_empty() {
        let mut doc: toml_edit::DocumentMut =
            text.parse()
                .map_err(|e: toml_edit::TomlError| ScenarioError {
                    origin: origin.to_string(),
                    line: e.span().map(|s| line_of_offset(&text, s.start)),
                    key: "(syntax)".into(),
                    message: one_line(e.message()),
                })?;
        for ov in overrides {
            let key = apply_override(&mut doc, ov).map_err(|message| ScenarioError {
                origin: format!("--set {ov}"),
                line: None,
                key: ov.split('=').next().unwrap_or("").trim().to_string(),
                message,
            })?;
            set_keys.push((key, ov.clone()));
        }
        text = doc.to_string();
    }
    let origin_of = |key: &str, line: Option<usize>| -> (String, Option<usize>) {
        let norm = |k: &str| k.replace('[', ".").replace(']', "");
        match set_keys.iter().rev().find(|(k, _)| norm(k) == norm(key)) {
            Some((_, ov)) => (format!("--set {ov}"), None),
            None => (origin.to_string(), line),
        }
    };

    let de = toml::Deserializer::new(&text);
    let scenario: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.inner();
        let message = one_line(inner.message());
        let key = match message
            .strip_prefix("unknown field `")
            .and_then(|r| r.split('`').next())
        {
            Some(field) if path == "." || path.is_empty() => field.to_string(),
            Some(field) if !path.ends_with(field) => format!("{path}.{field}"),
            _ if path == "." => "(syntax)".to_string(),
            _ => path,
        };
        let line = inner.span().map(|s| line_of_offset(&text, s.start));
        let (origin, line) = origin_of(&key, line);
        ScenarioError {
            origin,
            line,
            key,
            message,
        }
    })?;
    scenario.validate().map_err(|(key, message)| {
        let (origin, line) = origin_of(&key, line_of_key(&text, &key));
        // A check across keys can fail on a key the file holds because of a --set of another.
        let message = if set_keys.is_empty() || origin.starts_with("--set") {
            message
        } else {
            let edits: Vec<String> = set_keys
                .iter()
                .map(|(_, ov)| format!("--set {ov}"))
                .collect();
            format!("{message} (with {})", edits.join(", "))
        };
        ScenarioError {
            origin,
            line,
            key,
            message,
        }
    })?;
    Ok(scenario)
}

/// A parser's message on one line; never empty (the TOML parser gives none for some inputs,
/// such as a key with no value at the end of the file).
fn one_line(s: &str) -> String {
    let line = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if line.is_empty() {
        "not valid TOML here (a key without a value, or an unfinished line?)".into()
    } else {
        line
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::moment::Saturation;

    fn err(text: &str, overrides: &[&str]) -> ScenarioError {
        let ov: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        load(text, "bad.toml", &ov).unwrap_err()
    }

    #[test]
    fn overrides_edit_the_tree_before_parsing() {
        let ov = vec![
            "beads.susceptibility=0.8".to_string(),
            "beads.saturation_model=langevin".to_string(),
            "magnet.sheets[1].pole_density_T=-1.2".to_string(),
            "magnet.bias_T=[0, 0, 0.5]".to_string(),
            "magnet.bias_T.2=0.25".to_string(),
            "seed=7".to_string(),
        ];
        let s = load(super::super::DEFAULT_TOML, "default.toml", &ov).unwrap();
        assert_eq!(s.beads.susceptibility, 0.8);
        assert_eq!(s.beads.saturation_model, Saturation::Langevin);
        assert_eq!(s.magnet.sheets[1].pole_density_t, -1.2);
        assert_eq!(s.magnet.bias_t, [0.0, 0.0, 0.25]);
        assert_eq!(s.seed, 7);
        // An override creates missing tables in a sparse file.
        let s = load("", "empty.toml", &["fluid.profile=poiseuille".to_string()]).unwrap();
        assert_eq!(s.fluid.profile, crate::fluid::FlowProfile::Poiseuille);
    }

    #[test]
    fn typo_in_a_key_names_file_line_and_key() {
        let e = err("[beads]\nradius_m = 1e-6\nsuscept = 0.4\n", &[]);
        assert_eq!(e.origin, "bad.toml");
        assert_eq!(e.key, "beads.suscept");
        assert_eq!(e.line, Some(3));
        assert!(e.message.contains("unknown field"), "{e}");
        assert!(!e.to_string().contains('\n'));
    }

    #[test]
    fn non_numeric_value_is_a_type_error_with_its_key() {
        let e = err("[fluid]\nviscosity_Pa_s = \"thick\"\n", &[]);
        assert_eq!(e.key, "fluid.viscosity_Pa_s");
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("invalid type"), "{e}");
    }

    #[test]
    fn semantic_error_names_the_line_of_the_key() {
        let e = err("seed = 3\n[beads]\nradius_m = -1e-6\n", &[]);
        assert_eq!((e.key.as_str(), e.line), ("beads.radius_m", Some(3)));
        assert!(e.message.contains("> 0"), "{e}");
        let e = err(
            "[[magnet.sheets]]\ncenter_m = [0,0,1]\nsize_m = [1,1,1]\npole_density_T = 1\n",
            &[],
        );
        assert_eq!(e.key, "magnet.sheets[0].size_m");
        assert_eq!(e.line, Some(3));
    }

    #[test]
    fn errors_from_overrides_name_the_override() {
        let e = err("a=", &[]);
        assert_eq!(e.key, "(syntax)");
        assert!(e.message.contains("not valid TOML"), "{e}");
        let e = err("", &["beads.radius_m=1e-3"]);
        assert_eq!(e.key, "channel.width_m");
        assert!(
            e.message.ends_with("(with --set beads.radius_m=1e-3)"),
            "{e}"
        );
        let e = err("", &["beads.radius_m=-2"]);
        assert_eq!(e.origin, "--set beads.radius_m=-2");
        let e = err("", &["beads.radius_m"]);
        assert!(e.message.contains("KEY=VALUE"));
        let e = err("", &["beads.radius=3"]);
        assert_eq!(e.key, "beads.radius");
        assert_eq!(e.origin, "--set beads.radius=3");
        let e = load(
            super::super::DEFAULT_TOML,
            "d.toml",
            &["magnet.sheets[5].pole_density_T=1".into()],
        )
        .unwrap_err();
        assert!(e.message.contains("out of range"), "{e}");
        let e = err("", &["magnet.sheets[0].pole_density_T=1"]);
        assert!(e.message.contains("not an array"), "{e}");
    }

    #[test]
    fn syntax_error_has_a_line() {
        let e = err("[beads\nradius_m = 1\n", &[]);
        assert_eq!(e.line, Some(1));
    }
}
