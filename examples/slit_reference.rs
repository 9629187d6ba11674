//! The drag of a held chain of 10 touching beads spanning the 20 µm slit in its Poiseuille
//! flow, by the reference Stokes solver (`magbeads_core::hydro::stokes_reference`, no code
//! shared with the drag models), beside the free-draining, `"brinkman"` and `"rpy-slit"`
//! models.
//!
//!     cargo run --release --example slit_reference [--calibrate] [PATCH_UM[:GROWTH[:MAX_SPACING_UM]] ...]
//!
//! First it measures the solver's own error on a sphere translating between the plates (the
//! Faxén series, Happel & Brenner §7-4), at each patch radius (default 40, 80, 120 µm).

use magbeads_core::hydro::brinkman::Brinkman;
use magbeads_core::hydro::rpy::{held_by_mobility, held_drags, slit_block};
use magbeads_core::hydro::stokes_reference::{drags, held_column, Plates, Resolution, Sphere};
use magbeads_core::DVec3;
use std::f64::consts::PI;
use std::time::Instant;

const ETA: f64 = 0.015;
const A: f64 = 1e-6;
const B: f64 = 10e-6;
const MEAN: f64 = 460e-6;

/// The slit's Poiseuille flow of mean speed `MEAN`: 1.5·Ū·(1 − z²/b²) along y.
fn poiseuille(x: DVec3) -> DVec3 {
    DVec3::new(0.0, 1.5 * MEAN * (1.0 - (x.z / B).powi(2)).max(0.0), 0.0)
}

fn still(_: DVec3) -> DVec3 {
    DVec3::ZERO
}

/// The plates of `PATCH_UM[:GROWTH[:MAX_SPACING_UM]]` (defaults 0.15 and 5 µm).
fn plates(spec: &str) -> Plates {
    let v: Vec<f64> = spec
        .split(':')
        .map(|t| t.parse().expect("a number"))
        .collect();
    Plates {
        half_height: B,
        lower_only: false,
        patch_radius: v[0] * 1e-6,
        spacing_near: 0.5e-6,
        growth: v.get(1).copied().unwrap_or(0.15),
        max_spacing: v.get(2).copied().unwrap_or(5.0) * 1e-6,
    }
}

/// Faxén's wall factor for a sphere translating parallel midway (h = b) and at a quarter of
/// the gap (h = b/2 to the nearer plate), physics.md §5.2 and §11.
fn faxen(quarter: bool) -> f64 {
    if quarter {
        let l = A / (0.5 * B);
        1.0 / (1.0 - 0.6526 * l + 0.1475 * l.powi(3) - 0.131 * l.powi(4) - 0.0644 * l.powi(5))
    } else {
        let l = A / B;
        1.0 / (1.0 - 1.004 * l + 0.418 * l.powi(3) + 0.21 * l.powi(4) - 0.169 * l.powi(5))
    }
}

/// A sphere approaching the lower plate alone, its centre `h` radii from it, against Brenner's
/// exact series (physics.md §5.2: 3.036 at h/a = 1.5431, 1.413 at 3.7622).
fn calibrate_one_wall(p: &Plates, res: &Resolution) {
    for (h, brenner) in [(1.5431, 3.036), (3.7622, 1.413)] {
        let one = Plates {
            lower_only: true,
            ..*p
        };
        let s = [Sphere {
            centre: DVec3::new(0.0, 0.0, -B + h * A),
            radius: A,
            velocity: DVec3::new(0.0, 0.0, -MEAN),
        }];
        let d = drags(&s, Some(&one), &still, ETA, res)[0];
        let k = d.z / (6.0 * PI * ETA * A * MEAN);
        println!(
            "  sphere approaching one plate, h/a = {h}: K = {k:.4}, Brenner {brenner}, error {:+.2} %",
            100.0 * (k / brenner - 1.0)
        );
    }
}

fn calibrate(p: &Plates, res: &Resolution) {
    calibrate_one_wall(p, res);
    for quarter in [false, true] {
        let z = if quarter { -0.5 * B } else { 0.0 };
        let s = [Sphere {
            centre: DVec3::new(0.0, 0.0, z),
            radius: A,
            velocity: DVec3::new(0.0, MEAN, 0.0),
        }];
        let d = drags(&s, Some(p), &still, ETA, res)[0];
        let k = -d.y / (6.0 * PI * ETA * A * MEAN);
        let f = faxen(quarter);
        println!(
            "  sphere {}: K = {k:.4}, Faxén {f:.4}, error {:+.2} %",
            if quarter {
                "at a quarter of the gap"
            } else {
                "midway"
            },
            100.0 * (k / f - 1.0)
        );
    }
}

fn main() {
    let mut patches: Vec<String> = std::env::args().skip(1).collect();
    let calibrate_only = patches.first().is_some_and(|a| a == "--calibrate");
    if calibrate_only {
        patches.remove(0);
    }
    if patches.is_empty() {
        patches = vec!["40".into(), "80".into(), "120".into()];
    }
    let res = Resolution {
        sources_per_sphere: 120,
        ..Resolution::default()
    };
    let chain = held_column(10, A, B);
    let free: Vec<f64> = chain
        .iter()
        .map(|s| 6.0 * PI * ETA * A * poiseuille(s.centre).y)
        .collect();
    let post = 2.0 * B * 4.0 * PI * ETA * Brinkman::new(ETA, 2.0 * B).post_coefficient(A) * MEAN;
    let centres: Vec<DVec3> = chain.iter().map(|s| s.centre).collect();
    let rpy_free = held_drags(&centres, A, None, ETA, &poiseuille);
    let rpy_slit = held_drags(&centres, A, Some(B), ETA, &poiseuille);
    let u: Vec<DVec3> = centres.iter().map(|p| poiseuille(*p)).collect();
    let model = held_by_mobility(
        centres.len(),
        |i, j| slit_block(&centres, i, j, A, B, ETA),
        &u,
    );
    let total = |d: &[DVec3]| d.iter().map(|v| v.y).sum::<f64>();
    println!("held chain of 10 beads (a = 1 µm) spanning a 20 µm slit, mean flow 460 µm/s");
    println!(
        "  free-draining total {:.2} pN, brinkman total {:.2} pN, RPY unbounded {:.2} pN, RPY with \
         the plates' self corrections {:.2} pN (middle bead {:.2} / {:.2} pN, at a plate {:.2} / {:.2} pN), \
         rpy-slit {:.2} pN (middle {:.2} pN, at a plate {:.2} pN)",
        free.iter().sum::<f64>() * 1e12,
        post * 1e12,
        total(&rpy_free) * 1e12,
        total(&rpy_slit) * 1e12,
        rpy_free[4].y * 1e12,
        rpy_slit[4].y * 1e12,
        rpy_free[0].y * 1e12,
        rpy_slit[0].y * 1e12,
        total(&model) * 1e12,
        model[4].y * 1e12,
        model[0].y * 1e12,
    );
    let model_total = total(&model);
    for spec in &patches {
        let p = plates(spec);
        println!(
            "patch radius {:.0} µm, spacing 0.5 µm growing by {} up to {:.1} µm:",
            p.patch_radius * 1e6,
            p.growth,
            p.max_spacing * 1e6
        );
        calibrate(&p, &res);
        if calibrate_only {
            continue;
        }
        let t = Instant::now();
        let d = drags(&chain, Some(&p), &poiseuille, ETA, &res);
        let total: f64 = d.iter().map(|v| v.y).sum();
        println!(
            "  chain ({:.1} s): total {:.2} pN = {:.3} × free-draining, {:.3} × brinkman, {:.3} × rpy-slit",
            t.elapsed().as_secs_f64(),
            total * 1e12,
            total / free.iter().sum::<f64>(),
            total / post,
            total / model_total
        );
        for (k, (v, f)) in d.iter().zip(&free).enumerate() {
            println!(
                "    bead {k}: z = {:+.0} µm  {:8.3} pN  (free-draining {:8.3} pN)",
                chain[k].centre.z * 1e6,
                v.y * 1e12,
                f * 1e12
            );
        }
    }
}
