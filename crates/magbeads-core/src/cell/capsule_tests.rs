//! The spherical capsule against the closed form of a pressurised elastic shell (docs/CELL.md,
//! "Cell types"). A capsule of radius R whose membrane has the 2-D area modulus K (a
//! triangulated network of linear springs k₁: K = √3·k₁/2), a global area constraint k_A, a
//! local one k_a and a volume constraint k_V, under an inner pressure p, dilates uniformly by
//! the strain ε with p − 3k_V·ε = 2T/R (Laplace) and the tension T = 2(K + k_A + k_a)·ε:
//! ε = p / (4(K + k_A + k_a)/R + 3k_V). Bending does not enter a uniform dilation (the hinges
//! keep their angles).

use super::model::{CellLaw, CellModel};
use super::CellShape;
use glam::DVec3;

/// The mean radial strain of `model`'s mesh relaxed under the inner pressure `p` (Pa): its
/// bonds and membrane terms plus the pressure's force p·∂V/∂r on each node, relaxed by steepest
/// descent until the largest force is 1e-6 of the pressure's.
fn inflation_strain(model: &CellModel, p: f64) -> f64 {
    let mesh = model.build_mesh();
    let bonds = model.bonds(&mesh);
    let mut surface = model.surface(&mesh);
    let n = mesh.nodes.len();
    let ids: Vec<u32> = (0..n as u32).collect();
    let mut pos = mesh.nodes.clone();
    let mut force = vec![DVec3::ZERO; n];
    // Below the stability limit of the stiffest node (about six bonds of k₁ each).
    let step = 0.05 / model.k1_n_per_m;
    let pressure_scale = p * mesh.area() / n as f64;
    for _ in 0..200_000 {
        force.iter_mut().for_each(|f| *f = DVec3::ZERO);
        for b in &bonds {
            let f = b.force(pos[b.a as usize] - pos[b.b as usize]);
            force[b.a as usize] += f;
            force[b.b as usize] -= f;
        }
        if let Some(s) = surface.as_mut() {
            s.add_forces(&pos, &ids, &mut force);
        }
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| pos[i as usize]);
            force[t[0] as usize] += p * b.cross(c) / 6.0;
            force[t[1] as usize] += p * c.cross(a) / 6.0;
            force[t[2] as usize] += p * a.cross(b) / 6.0;
        }
        let largest = force.iter().map(|f| f.length()).fold(0.0, f64::max);
        if largest < 1e-6 * pressure_scale {
            break;
        }
        for (x, f) in pos.iter_mut().zip(&force) {
            *x += step * *f;
        }
    }
    let centre = pos.iter().copied().sum::<DVec3>() / n as f64;
    let mean =
        |ps: &[DVec3], c: DVec3| ps.iter().map(|q| (*q - c).length()).sum::<f64>() / n as f64;
    mean(&pos, centre) / mean(&mesh.nodes, DVec3::ZERO) - 1.0
}

/// A 12 µm capsule at 0.8 µm spacing with linear springs of k₁ (N/m), bending on, and the
/// constraints given.
fn capsule(k1: f64, k_area: f64, k_local: f64, k_volume: f64) -> CellModel {
    capsule_at(0.8e-6, k1, k_area, k_local, k_volume)
}

/// The same capsule at node spacing `spacing` (m).
fn capsule_at(spacing: f64, k1: f64, k_area: f64, k_local: f64, k_volume: f64) -> CellModel {
    CellModel {
        shape: CellShape::Sphere { diameter_m: 12e-6 },
        area_stiffness_n_per_m: k_area,
        local_area_stiffness_n_per_m: k_local,
        volume_stiffness_n_per_m2: k_volume,
        bending_stiffness_j: 4e-18,
        ..CellModel::with_law(CellLaw::LinearQuadratic, 0.0, k1, spacing)
    }
}

#[test]
fn a_pressurised_capsule_dilates_as_the_elastic_shell_with_and_without_its_volume_held() {
    let (k1, r) = (2.6e-3, 6e-6);
    let area_modulus = 3f64.sqrt() * k1 / 2.0;
    // (k_A, k_a, k_V): springs alone, with the volume held, with both area terms.
    for (k_area, k_local, k_volume) in [(0.0, 0.0, 0.0), (0.0, 0.0, 5e3), (1e-3, 5e-4, 0.0)] {
        let model = capsule(k1, k_area, k_local, k_volume);
        let expect = |p: f64| p / (4.0 * (area_modulus + k_area + k_local) / r + 3.0 * k_volume);
        // Small strain, 1e-3: measured within 0.2 % of the closed form.
        let p = 1e-3 / expect(1.0);
        let got = inflation_strain(&model, p);
        let want = expect(p);
        assert!(
            (got / want - 1.0).abs() < 0.01,
            "k_A {k_area}, k_a {k_local}, k_V {k_volume}: strain {got:e}, closed form {want:e}"
        );
    }
}

#[test]
fn holding_the_volume_stiffens_the_capsule_by_the_closed_forms_ratio() {
    // The ratio of the two strains at one pressure leaves the mesh's discrete area modulus
    // out to first order: (4K/R + 3k_V)/(4K/R).
    let (k1, r, k_volume) = (2.6e-3, 6e-6, 5e3);
    let membrane = 4.0 * 3f64.sqrt() * k1 / 2.0 / r;
    let p = 1.0;
    let free = inflation_strain(&capsule(k1, 0.0, 0.0, 0.0), p);
    let held = inflation_strain(&capsule(k1, 0.0, 0.0, k_volume), p);
    let want = (membrane + 3.0 * k_volume) / membrane;
    assert!(
        (free / held / want - 1.0).abs() < 0.01,
        "{} against {want}",
        free / held
    );
}

#[test]
fn the_coarse_mesh_of_the_quick_filter_study_dilates_as_the_fine_one() {
    // studies/quick/filter_chip.toml meshes the 12 µm tumour cell at 2 µm: the network's area
    // modulus, and so the capsule's response to a uniform dilation, does not depend on the
    // spacing; the closed form holds there too (measured within 1 %).
    let (k1, r, k_volume) = (2.6e-3, 6e-6, 5e3);
    let area_modulus = 3f64.sqrt() * k1 / 2.0;
    let p = 1e-3 * (4.0 * area_modulus / r + 3.0 * k_volume);
    let got = inflation_strain(&capsule_at(2e-6, k1, 0.0, 0.0, k_volume), p);
    assert!(
        (got / 1e-3 - 1.0).abs() < 0.02,
        "strain {got:e}, closed form 1e-3"
    );
}
