//! Readers for the dipolar reference files in `tests/data/` (made by independent numpy scripts).

use glam::DVec3;
use std::path::PathBuf;

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn rows(name: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path(name)).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.trim().parse().unwrap()).collect())
        .collect()
}

/// Positions and moments of an interchange CSV.
pub fn config(name: &str) -> (Vec<DVec3>, Vec<DVec3>) {
    rows(name)
        .into_iter()
        .map(|r| (DVec3::new(r[0], r[1], r[2]), DVec3::new(r[3], r[4], r[5])))
        .unzip()
}

/// Forces and torques of a reference output CSV.
pub fn forces_torques(name: &str) -> (Vec<DVec3>, Vec<DVec3>) {
    rows(name)
        .into_iter()
        .map(|r| (DVec3::new(r[0], r[1], r[2]), DVec3::new(r[3], r[4], r[5])))
        .unzip()
}

/// A number from a sidecar JSON file (`"key": value` on one line or after it).
pub fn json_number(name: &str, key: &str) -> f64 {
    let text = std::fs::read_to_string(path(name)).unwrap();
    let at = text.find(&format!("\"{key}\"")).unwrap();
    let rest = &text[at..];
    let colon = rest.find(':').unwrap();
    let tail = rest[colon + 1..].trim_start();
    let end = tail.find([',', '\n', '}']).unwrap();
    tail[..end].trim().parse().unwrap()
}

/// Box lengths of a configuration from its sidecar JSON.
pub fn box_lengths(name: &str) -> DVec3 {
    let text = std::fs::read_to_string(path(&format!("{name}.json"))).unwrap();
    let at = text.find("\"box_hi\"").unwrap();
    let rest = &text[at..];
    let open = rest.find('[').unwrap();
    let close = rest.find(']').unwrap();
    let v: Vec<f64> = rest[open + 1..close]
        .split(',')
        .map(|c| c.trim().parse().unwrap())
        .collect();
    DVec3::new(v[0], v[1], v[2])
}

pub use super::rel_rms;
