//! The optical-tweezers stretch test of the red blood cell (Hénon et al. 1999, Mills et al. 2004):
//! the meshed cell is held by two opposite patches at its rim, the nodes within a bead radius
//! of the rim points (±R, 0, 0), pulled apart with ±F shared equally among each patch's nodes,
//! and relaxed to rest at each force (largest node speed below a tolerance) by the overdamped
//! dynamics with the cell's bonds as the only internal force (an isolated cell: no contacts,
//! no walls, no magnet, still fluid). The axial diameter is the extent of the node centres
//! along the force, the transverse one across it in the disc plane.

use crate::cell::body::CellBody;
use crate::cell::mills::{interpolate, MeasuredPoint};
use crate::cell::model::{CellDrag, CellModel};
use crate::cell::Mesh;
use crate::dipole::{DipoleSettings, SolverChoice};
use crate::dynamics::forces::{External, ForceTerm};
use crate::dynamics::near::Walls;
use crate::dynamics::particles::Particles;
use crate::dynamics::{DynamicsError, DynamicsSettings, Simulation};
use crate::field::Magnet;
use crate::fluid::{Flow, FlowProfile};
use crate::mutual::InductionSettings;
use glam::DVec3;

/// Contact stiffness of the test's nodes, N/m: the isolated cell has no contact term, but its
/// nodes watch each other's approach (the step control's neighbour criterion and the contacts
/// that close within a step), softly.
pub const NODE_STIFFNESS_N_PER_M: f64 = 1e-3;

/// The stretch test of a cell model: how it is held and when it counts as relaxed.
#[derive(Clone, Debug, PartialEq)]
pub struct StretchTest {
    /// The cell (its drag and node stiffness are the test's: 6πη·r per node in the test's
    /// buffer, [`NODE_STIFFNESS_N_PER_M`]).
    pub cell: CellModel,
    /// Radius of the patch of nodes each bead holds, m (the 2 µm beads of the experiment).
    pub patch_radius_m: f64,
    /// Viscosity of the fluid, Pa·s (sets the time scale of the relaxation, not its end state).
    pub viscosity_pa_s: f64,
    /// Relaxed when the largest node speed falls below this, m/s.
    pub tolerance_m_per_s: f64,
    /// Most steps per force before giving up.
    pub max_steps: u64,
}

impl Default for StretchTest {
    fn default() -> Self {
        StretchTest {
            cell: CellModel::default(),
            patch_radius_m: 1e-6,
            viscosity_pa_s: 1e-3,
            tolerance_m_per_s: 1e-7,
            max_steps: 200_000,
        }
    }
}

impl StretchTest {
    /// The test of `cell` with the other settings at their defaults.
    pub fn of(cell: CellModel) -> StretchTest {
        StretchTest {
            cell,
            ..StretchTest::default()
        }
    }
}

/// The cell at one force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StretchPoint {
    /// Force on each patch, N.
    pub force_n: f64,
    /// Diameter along the force, m.
    pub axial_m: f64,
    /// Diameter across it in the disc plane, m.
    pub transverse_m: f64,
    /// Midpoints of the node extents along the force and across it, m (0 for a cell pulled
    /// symmetrically by ±F about its centre at the origin).
    pub midpoint_m: [f64; 2],
    /// Steps taken to relax.
    pub steps: u64,
    /// Largest node speed at the end, m/s.
    pub speed_m_per_s: f64,
}

/// The relaxation did not reach the tolerance.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StretchError {
    /// The dynamics failed.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// Too many steps.
    #[error("the cell did not relax at F = {force_n:e} N within {steps} steps (largest node speed {speed:e} m/s, tolerance {tolerance:e} m/s)")]
    NotRelaxed {
        /// Force, N.
        force_n: f64,
        /// Steps taken.
        steps: u64,
        /// Largest node speed, m/s.
        speed: f64,
        /// Tolerance, m/s.
        tolerance: f64,
    },
}

/// Node indices of the two patches: within `patch_radius_m` of (−R, 0, 0) and (R, 0, 0).
pub fn patches(mesh: &Mesh, test: &StretchTest) -> [Vec<u32>; 2] {
    let rim = test.cell.shape.radius();
    [-1.0, 1.0].map(|side| {
        let at = DVec3::new(side * rim, 0.0, 0.0);
        (0..mesh.nodes.len() as u32)
            .filter(|&i| (mesh.nodes[i as usize] - at).length() <= test.patch_radius_m)
            .collect()
    })
}

/// The simulation of the isolated cell at the origin, axis along z: its nodes (6πη·r drag in
/// the test's buffer, the test's node stiffness, watching each other), its bonds, the patch
/// forces ([`External`], the term at [`PATCH_TERM`]) and its membrane terms.
fn cell_simulation(test: &StretchTest) -> Simulation {
    let far = 1e-3;
    let flow = Flow::new(
        test.viscosity_pa_s,
        1000.0,
        0.0,
        FlowProfile::Uniform,
        far,
        far,
    );
    let cell = CellModel {
        drag: CellDrag::PerNode,
        node_stiffness_n_per_m: NODE_STIFFNESS_N_PER_M,
        ..test.cell.clone()
    };
    let mut body = CellBody::new(&cell, DVec3::ZERO, DVec3::Z, test.viscosity_pa_s);
    body.species.touches_own_kind = true;
    let mut particles = Particles::default();
    particles.add_body(&body);
    // Static end states only: steps may move neighbours by a fifth of a node radius, and no
    // overlap criterion applies (the model has no contacts).
    let settings = DynamicsSettings {
        max_relative_displacement: 0.2,
        max_overlap: 1e9,
        dt_max_s: 1.0,
        ..DynamicsSettings::default()
    };
    let induction = InductionSettings {
        enabled: false,
        ..InductionSettings::default()
    };
    let dipoles = DipoleSettings {
        solver: SolverChoice::Direct,
        ..Default::default()
    };
    let magnet = Magnet {
        sheets: Vec::new(),
        bias: DVec3::ZERO,
    };
    let walls = Walls {
        half_width: far,
        half_height: far,
    };
    let mut terms = particles.body_terms();
    let external: Box<dyn ForceTerm> = Box::new(External::default());
    terms.insert(PATCH_TERM, external);
    let mut sim = Simulation::new(
        magnet,
        flow,
        walls,
        1.0,
        particles.species,
        particles.species_of,
        dipoles,
        induction,
        settings,
        particles.pos,
    );
    sim.terms = terms;
    sim
}

/// Index of the patch forces among the test's terms (after the bonds, before the membrane).
const PATCH_TERM: usize = 1;

/// Midpoint of the node centres' extent along `axis`, m.
fn midpoint(pos: &[DVec3], axis: usize) -> f64 {
    let (lo, hi) = span(pos, axis);
    0.5 * (lo + hi)
}

/// Extent of the node centres along `axis`, m.
fn extent(pos: &[DVec3], axis: usize) -> f64 {
    let (lo, hi) = span(pos, axis);
    hi - lo
}

/// Smallest and largest coordinate of the node centres along `axis`, m.
fn span(pos: &[DVec3], axis: usize) -> (f64, f64) {
    pos.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[axis]), b.max(p[axis]))
        })
}

/// Largest force of the small-strain fit D_T = D0 − F/(2πµ), N (Hénon's linear regime).
pub const LINEAR_REGIME_N: f64 = 40e-12;

/// Relaxes the cell at each force of `forces` (N per patch, in the order given, each from the
/// last one's rest state); `progress` is called after each force.
pub fn stretch(
    test: &StretchTest,
    forces: &[f64],
    mut progress: impl FnMut(&StretchPoint),
) -> Result<Vec<StretchPoint>, StretchError> {
    let mesh = test.cell.build_mesh();
    let [left, right] = patches(&mesh, test);
    let mut sim = cell_simulation(test);
    let mut out = Vec::with_capacity(forces.len());
    for &f in forces {
        let pull: Vec<(u32, DVec3)> = left
            .iter()
            .map(|&i| (i, DVec3::new(-f / left.len() as f64, 0.0, 0.0)))
            .chain(
                right
                    .iter()
                    .map(|&i| (i, DVec3::new(f / right.len() as f64, 0.0, 0.0))),
            )
            .collect();
        sim.terms[PATCH_TERM] = Box::new(External { forces: pull });
        let start = sim.state.steps;
        let speed = loop {
            sim.evaluate()?;
            let speed = sim
                .eval
                .velocity
                .iter()
                .map(|v| v.length())
                .fold(0.0, f64::max);
            let steps = sim.state.steps - start;
            if speed < test.tolerance_m_per_s {
                break speed;
            }
            if steps >= test.max_steps {
                return Err(StretchError::NotRelaxed {
                    force_n: f,
                    steps,
                    speed,
                    tolerance: test.tolerance_m_per_s,
                });
            }
            sim.step(f64::INFINITY)?;
        };
        let point = StretchPoint {
            force_n: f,
            axial_m: extent(&sim.state.pos, 0),
            transverse_m: extent(&sim.state.pos, 1),
            midpoint_m: [midpoint(&sim.state.pos, 0), midpoint(&sim.state.pos, 1)],
            steps: sim.state.steps - start,
            speed_m_per_s: speed,
        };
        progress(&point);
        out.push(point);
    }
    Ok(out)
}

/// Shear modulus µ (N/m) of the fit D_T = D_T(0) − F/(2πµ) to the points with 0 < F ≤
/// `max_force_n` (least squares through the zero-force diameter); `None` with no such point
/// or no shrinking.
pub fn shear_modulus(points: &[StretchPoint], max_force_n: f64) -> Option<f64> {
    let d0 = points.iter().find(|p| p.force_n == 0.0)?.transverse_m;
    let (mut sff, mut sfd) = (0.0, 0.0);
    for p in points
        .iter()
        .filter(|p| p.force_n > 0.0 && p.force_n <= max_force_n)
    {
        sff += p.force_n * p.force_n;
        sfd += p.force_n * (d0 - p.transverse_m);
    }
    if sff == 0.0 || sfd <= 0.0 {
        return None;
    }
    // d0 − D_T = F·s with s = sfd/sff = 1/(2πµ).
    Some(sff / (2.0 * std::f64::consts::PI * sfd))
}

/// Root-mean-square distance (m) of the model's diameters from the measured ones, over the
/// measured forces inside the model's force range (both diameters), and the points used.
pub fn residual(points: &[StretchPoint], data: &[MeasuredPoint]) -> (Option<f64>, usize) {
    let axial: Vec<(f64, f64)> = points.iter().map(|p| (p.force_n, p.axial_m)).collect();
    let transverse: Vec<(f64, f64)> = points.iter().map(|p| (p.force_n, p.transverse_m)).collect();
    let (mut sum, mut count) = (0.0, 0);
    for d in data {
        if let (Some(a), Some(t)) = (
            interpolate(&axial, d.force_n),
            interpolate(&transverse, d.force_n),
        ) {
            sum += (a - d.axial_m.0).powi(2) + (t - d.transverse_m.0).powi(2);
            count += 1;
        }
    }
    (
        (count > 0).then(|| (sum / (2 * count) as f64).sqrt()),
        count,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::cell::mills::mills2004;
    use crate::cell::MeshKind;

    /// The test of the paper's cell with `edit` applied to it.
    fn test_of(edit: impl FnOnce(&mut CellModel)) -> StretchTest {
        let mut cell = CellModel::default();
        edit(&mut cell);
        StretchTest::of(cell)
    }

    #[test]
    fn the_patches_sit_at_the_rim() {
        let test = StretchTest::default();
        let mesh = test.cell.build_mesh();
        let [l, r] = patches(&mesh, &test);
        assert!(
            l.len() >= 4 && l.len() == r.len(),
            "{} {}",
            l.len(),
            r.len()
        );
        let rim = test.cell.shape.radius();
        for (side, patch) in [(-1.0, &l), (1.0, &r)] {
            for &i in patch.iter() {
                let p = mesh.nodes[i as usize];
                assert!(p.x * side > rim - test.patch_radius_m, "{p}");
            }
        }
    }

    #[test]
    fn zero_load_keeps_the_rest_shape_and_the_curve_is_monotonic_and_centred() {
        // A coarse mesh (1 µm spacing) keeps the test short.
        let test = test_of(|c| {
            c.k1_n_per_m = 2e-6;
            c.spacing_m = 1e-6;
        });
        let points = stretch(&test, &[0.0, 20e-12, 60e-12], |p| println!("{p:?}")).unwrap();
        assert_eq!(points[0].steps, 0, "at rest from the start");
        assert!((points[0].axial_m - 7.82e-6).abs() < 1e-12);
        for w in points.windows(2) {
            assert!(w[1].axial_m > w[0].axial_m, "{:?}", w);
            assert!(w[1].transverse_m < w[0].transverse_m, "{:?}", w);
        }
        // Pulled by ±F, the cell stays centred and mirror-symmetric: the patches at −x and +x
        // move out by the same amount, and nothing drifts across.
        for p in &points {
            assert!(p.speed_m_per_s < test.tolerance_m_per_s);
            assert!(
                p.midpoint_m[0].abs() < 1e-3 * p.axial_m
                    && p.midpoint_m[1].abs() < 1e-3 * p.axial_m,
                "{p:?}"
            );
        }
    }

    #[test]
    fn a_volume_constraint_relaxes_and_holds_the_cell_wider() {
        // The global force relaxes, and a cell that may not lose volume narrows less under the
        // same pull.
        let base = test_of(|c| c.spacing_m = 1e-6);
        let held = test_of(|c| {
            c.spacing_m = 1e-6;
            c.volume_stiffness_n_per_m2 = 100.0;
        });
        let free = stretch(&base, &[0.0, 20e-12], |_| {}).unwrap();
        let kept = stretch(&held, &[0.0, 20e-12], |_| {}).unwrap();
        assert!(kept[1].speed_m_per_s < held.tolerance_m_per_s);
        // Implicit in its stiff direction, the constraint relaxes in as few steps as the free
        // cell (879 steps when it was explicit).
        println!("steps: free {}, held {}", free[1].steps, kept[1].steps);
        assert!(kept[1].steps <= 2 * free[1].steps.max(50), "{:?}", kept[1]);
        assert!(
            kept[1].transverse_m > free[1].transverse_m + 0.1e-6,
            "{:?} vs {:?}",
            kept[1],
            free[1]
        );
    }

    #[test]
    fn bending_keeps_the_stretched_cell_from_folding() {
        // Without bending the springs' zero stiffness at rest lets the pulled disc fold across
        // the force; a membrane of bending stiffness κ ≈ 2e-19 J stays open.
        // (At 0.5 µm spacing: on the 1 µm mesh the disc does not fold without bending.)
        let base = StretchTest::default();
        let stiff = test_of(|c| c.bending_stiffness_j = 2.3e-19);
        let forces = [0.0, 100e-12, 200e-12];
        let folded = stretch(&base, &forces, |_| {}).unwrap();
        let open = stretch(&stiff, &forces, |_| {}).unwrap();
        println!(
            "without bending {:?}\nwith bending {:?}",
            folded[2], open[2]
        );
        assert!(open
            .iter()
            .all(|p| p.speed_m_per_s < stiff.tolerance_m_per_s));
        assert!(open[2].transverse_m > folded[2].transverse_m + 1e-6);
        for w in open.windows(2) {
            assert!(w[1].axial_m > w[0].axial_m && w[1].transverse_m < w[0].transverse_m);
        }
    }

    #[test]
    fn the_orthogonal_grid_stretches_monotonically_and_gives_way_more_than_the_triangulation() {
        // Springs along rings and meridians only: no spring resists shear across a grid
        // cell, so the same constants narrow the cell more than on the triangulation.
        let triangles = test_of(|c| c.spacing_m = 1e-6);
        let grid = test_of(|c| {
            c.spacing_m = 1e-6;
            c.mesh = MeshKind::Grid;
        });
        let forces = [0.0, 20e-12, 60e-12];
        let on_grid = stretch(&grid, &forces, |_| {}).unwrap();
        let on_triangles = stretch(&triangles, &forces, |_| {}).unwrap();
        assert_eq!(on_grid[0].steps, 0, "the grid's rest shape is at rest");
        for w in on_grid.windows(2) {
            assert!(w[1].axial_m > w[0].axial_m && w[1].transverse_m < w[0].transverse_m);
        }
        assert!(on_grid
            .iter()
            .all(|p| p.speed_m_per_s < grid.tolerance_m_per_s));
        assert!(on_grid[2].transverse_m < on_triangles[2].transverse_m - 1e-6);
    }

    #[test]
    fn the_shear_modulus_fit_recovers_a_linear_curve() {
        // D_T = 7.8 µm − F/(2π·2.5 µN/m) exactly.
        let mu = 2.5e-6;
        let points: Vec<StretchPoint> = [0.0, 10e-12, 20e-12, 30e-12, 100e-12]
            .iter()
            .map(|&f| StretchPoint {
                force_n: f,
                axial_m: 0.0,
                transverse_m: 7.8e-6 - f / (2.0 * std::f64::consts::PI * mu)
                    + if f > 50e-12 { 1e-6 } else { 0.0 },
                midpoint_m: [0.0; 2],
                steps: 0,
                speed_m_per_s: 0.0,
            })
            .collect();
        let fitted = shear_modulus(&points, 40e-12).unwrap();
        assert!((fitted / mu - 1.0).abs() < 1e-9, "{fitted:e}");
    }

    /// Model points with the diameters of `data` shifted by `shift` (m), at the data's forces.
    fn points_of(data: &[MeasuredPoint], shift: f64) -> Vec<StretchPoint> {
        data.iter()
            .map(|d| StretchPoint {
                force_n: d.force_n,
                axial_m: d.axial_m.0 + shift,
                transverse_m: d.transverse_m.0 - shift,
                midpoint_m: [0.0; 2],
                steps: 0,
                speed_m_per_s: 0.0,
            })
            .collect()
    }

    #[test]
    fn the_residual_is_the_rms_distance_over_both_diameters() {
        let data = mills2004();
        let (same, n) = residual(&points_of(&data, 0.0), &data);
        assert_eq!((same, n), (Some(0.0), data.len()));
        let (shifted, _) = residual(&points_of(&data, 1e-6), &data);
        assert!((shifted.unwrap() - 1e-6).abs() < 1e-15, "{shifted:?}");
        // One diameter off by 2 µm at every point: rms over both is √2 µm.
        let mut one: Vec<StretchPoint> = points_of(&data, 0.0);
        for p in &mut one {
            p.axial_m += 2e-6;
        }
        let (r, _) = residual(&one, &data);
        assert!((r.unwrap() - 2f64.sqrt() * 1e-6).abs() < 1e-15, "{r:?}");
        // A curve beyond the data's forces overlaps none of them.
        let far: Vec<StretchPoint> = points_of(&data, 0.0)
            .into_iter()
            .map(|p| StretchPoint {
                force_n: p.force_n + 1e-9,
                ..p
            })
            .collect();
        assert_eq!(residual(&far, &data), (None, 0));
        // Only the data inside the curve's force range count.
        let half = &points_of(&data, 1e-6)[..data.len() / 2];
        let (r, n) = residual(half, &data);
        assert_eq!(n, data.len() / 2);
        assert!((r.unwrap() - 1e-6).abs() < 1e-15);
    }
}
