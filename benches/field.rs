//! Speed of the magnet field: B and ∇B of the canonical two-sheet magnet per point.
//! Run with `cargo bench --bench field`; prints a table (ns per evaluation).

use magbeads_core::scenario::Scenario;
use magbeads_core::DVec3;
use std::time::Instant;

fn main() {
    let magnet = Scenario::default().magnet();
    let n = 200_000;
    let pts: Vec<DVec3> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            DVec3::new(
                25e-6 * (t * 7.0).sin(),
                -5e-3 + 10e-3 * t,
                10e-6 * (t * 13.0).cos(),
            )
        })
        .collect();
    let start = Instant::now();
    let mut acc = 0.0;
    for p in &pts {
        acc += magnet.field(*p).expect("inside the channel").b.z;
    }
    let per = start.elapsed().as_secs_f64() / n as f64;
    println!(
        "| bench | ns per point |\n|---|---|\n| two-sheet B + grad | {:.1} |",
        per * 1e9
    );
    assert!(acc.is_finite());
}
