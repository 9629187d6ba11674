//! `magbeads bench generate`: random non-overlapping dipoles in the interchange format
//! (`x,y,z,mx,my,mz` plus a `.json` sidecar), the input of `magbeads bench dipoles`.

use crate::cli::BenchGenerateArgs;
use crate::input::{bad, parse_point};
use crate::output::write_atomically;
use magbeads_core::dynamics::placement;
use magbeads_core::DVec3;
use serde_json::json;

/// Largest dipole count accepted (about 100 MB of CSV).
const MAX_DIPOLES: usize = 2_000_000;

/// Box edges (reduced units) for `n` unit-diameter spheres at volume fraction `phi` with the
/// given edge ratios.
fn box_from_fraction(n: usize, phi: f64, aspect: DVec3) -> DVec3 {
    let volume = n as f64 * std::f64::consts::PI / 6.0 / phi;
    aspect * (volume / aspect.element_product()).cbrt()
}

/// Runs the subcommand.
pub fn run(a: &BenchGenerateArgs) -> anyhow::Result<()> {
    if a.count < 2 || a.count > MAX_DIPOLES {
        return Err(bad(format!(
            "--count must lie in [2, {MAX_DIPOLES}], got {}",
            a.count
        )));
    }
    if !(a.phi > 0.0 && a.phi <= 0.3) {
        return Err(bad(format!(
            "--phi must lie in (0, 0.3] (random placement), got {}",
            a.phi
        )));
    }
    let edges = match &a.box_size {
        Some(b) => {
            let l = DVec3::from_array(parse_point(b, "--box")?);
            if l.min_element() <= 1.0 {
                return Err(bad("--box: every edge must exceed 1 (the sphere diameter)"));
            }
            l
        }
        None if a.cubic => box_from_fraction(a.count, a.phi, DVec3::ONE),
        None => box_from_fraction(a.count, a.phi, DVec3::new(1.0, 1.0, 0.4)),
    };
    let pos = placement::random(&vec![0.5; a.count], DVec3::ZERO, edges, a.seed)
        .map_err(|e| bad(format!("--count {} in box {edges}: {e}", a.count)))?;
    let mom = placement::random_unit_vectors(a.count, a.seed);
    let mut csv = String::with_capacity(a.count * 120);
    csv.push_str("x,y,z,mx,my,mz\n");
    for (r, m) in pos.iter().zip(&mom) {
        csv.push_str(&format!(
            "{:?},{:?},{:?},{:?},{:?},{:?}\n",
            r.x, r.y, r.z, m.x, m.y, m.z
        ));
    }
    let phi = a.count as f64 * std::f64::consts::PI / 6.0 / edges.element_product();
    let sidecar = json!({
        "N": a.count,
        "seed": a.seed,
        "phi": phi,
        "box_lo": [0.0, 0.0, 0.0],
        "box_hi": edges.to_array(),
        "generator": format!("magbeads {} bench generate", env!("CARGO_PKG_VERSION")),
        "units": "reduced: diameter 1, |m| = 1, prefactor 1",
    });
    let side = a.out.with_file_name(format!(
        "{}.json",
        a.out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    ));
    let unwritable = |e: anyhow::Error| bad(format!("--out: {e:#}"));
    write_atomically(&a.out, csv.as_bytes()).map_err(unwritable)?;
    write_atomically(&side, format!("{sidecar:#}\n").as_bytes()).map_err(unwritable)?;
    eprintln!(
        "wrote {} dipoles in box {:.4},{:.4},{:.4} (phi {:.4}) to {}",
        a.count,
        edges.x,
        edges.y,
        edges.z,
        phi,
        a.out.display()
    );
    Ok(())
}
