//! Checks of `[[cells]]` and `[[cell_types]]`: each cell's constants and shape, the types'
//! names and sizes, and every cell inside the channel and clear of the others.

use super::validate::{fail, finite3, non_negative, positive, show, Check};
use super::{CellSpec, Scenario, ShapeKind};
use crate::cell::model::CellLaw;
use crate::cell::MeshKind;

/// Largest cell diameter accepted, m.
pub const MAX_CELL_DIAMETER_M: f64 = 100e-6;

/// The constants of one `[[cells]]` entry, checked as the scenario checks them; an error names
/// the entry's key (`law`, `k1_N_per_m`, …) without the `cells[k].` before it. Also what the
/// options of `stretch` and `cell-on-chain` are checked by, once they are written into a cell.
pub fn check_cell(c: &CellSpec) -> Check {
    let (lo, hi) = super::CELL_SPACING_RANGE_M;
    finite3("center_m", &c.center_m)?;
    finite3("normal", &c.normal)?;
    let n = glam::DVec3::from_array(c.normal).length();
    if (n - 1.0).abs() > 1e-6 {
        return fail(
            "normal",
            format!("must be a unit vector, got one of length {}", show(n)),
        );
    }
    if c.law == CellLaw::LinearQuadratic {
        // A linear law needs no quadratic part.
        non_negative("ks_scale", c.ks_scale)?;
        positive("k1_N_per_m", c.k1_n_per_m)?;
    } else {
        positive("ks_scale", c.ks_scale)?;
        // Unused by the paper's law, but written to every summary: a number all the same.
        non_negative("k1_N_per_m", c.k1_n_per_m)?;
    }
    if let Some(a) = &c.adhesion {
        check_adhesion(a)?;
    }
    positive("node_stiffness_N_per_m", c.node_stiffness_n_per_m)?;
    non_negative("area_stiffness_N_per_m", c.area_stiffness_n_per_m)?;
    non_negative("volume_stiffness_N_per_m2", c.volume_stiffness_n_per_m2)?;
    non_negative("bending_stiffness_J", c.bending_stiffness_j)?;
    non_negative(
        "local_area_stiffness_N_per_m",
        c.local_area_stiffness_n_per_m,
    )?;
    if !(lo..=hi).contains(&c.spacing_m) {
        return fail(
            "spacing_m",
            format!(
                "must lie in [{}, {}] m, got {}",
                show(lo),
                show(hi),
                show(c.spacing_m)
            ),
        );
    }
    check_shape(c)
}

/// Largest reach of an adhesive bond, m (receptor–ligand bonds reach tens of nm).
pub const MAX_ADHESION_REACH_M: f64 = 1e-6;

/// The constants of a cell's adhesion to the beads: rates and stiffness positive (k_off,0 may
/// be 0: bonds that break only under force), a reach up to [`MAX_ADHESION_REACH_M`].
fn check_adhesion(a: &crate::dynamics::adhesion::AdhesionSpec) -> Check {
    positive("adhesion.on_rate_per_s", a.on_rate_per_s)?;
    positive("adhesion.bond_stiffness_N_per_m", a.bond_stiffness_n_per_m)?;
    non_negative("adhesion.rest_length_m", a.rest_length_m)?;
    non_negative("adhesion.off_rate_per_s", a.off_rate_per_s)?;
    positive("adhesion.bell_force_N", a.bell_force_n)?;
    if !(a.reach_m > 0.0 && a.reach_m <= MAX_ADHESION_REACH_M) {
        return fail(
            "adhesion.reach_m",
            format!(
                "must lie in (0, {}] m, got {}",
                show(MAX_ADHESION_REACH_M),
                show(a.reach_m)
            ),
        );
    }
    Ok(())
}

/// The shape's diameter and the nucleus: a sphere needs a diameter of at least three node
/// spacings, is always triangulated, and its nucleus leaves room for the membrane's nodes; a
/// disc has no nucleus.
fn check_shape(c: &CellSpec) -> Check {
    let sphere = c.shape == ShapeKind::Sphere;
    let d = match c.diameter_m {
        Some(d) => d,
        None if sphere => return fail("diameter_m", "a sphere needs its diameter, m"),
        None => c.cell_shape().diameter_m(),
    };
    if !(d.is_finite() && d >= 3.0 * c.spacing_m && d <= MAX_CELL_DIAMETER_M) {
        return fail(
            "diameter_m",
            format!(
                "must lie in [3·spacing_m, {}] m = [{}, {}] m, got {}",
                show(MAX_CELL_DIAMETER_M),
                show(3.0 * c.spacing_m),
                show(MAX_CELL_DIAMETER_M),
                show(d)
            ),
        );
    }
    if sphere && c.mesh == MeshKind::Grid {
        return fail(
            "mesh",
            "a sphere is always triangulated; \"grid\" is the paper's mesh of the disc",
        );
    }
    non_negative("nucleus_diameter_m", c.nucleus_diameter_m)?;
    if c.nucleus_diameter_m > 0.0 && !sphere {
        return fail(
            "nucleus_diameter_m",
            "only a sphere has a nucleus (a red cell has none)",
        );
    }
    if c.nucleus_diameter_m > d - c.spacing_m {
        return fail(
            "nucleus_diameter_m",
            format!(
                "the nucleus ({} m) must fit inside the cell with room for the membrane's nodes: at most diameter_m − spacing_m = {} m",
                show(c.nucleus_diameter_m),
                show(d - c.spacing_m)
            ),
        );
    }
    Ok(())
}

/// A name of a cell type: letters, digits, `-` and `_`, not empty.
fn check_name(name: &str) -> Check {
    let ok = !name.is_empty()
        && name
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_');
    if ok {
        Ok(())
    } else {
        fail(
            "name",
            format!("must be a name of letters, digits, - and _, got {name:?}"),
        )
    }
}

impl Scenario {
    /// `[[cell_types]]`: each named once, without a position, its constants in range (whether
    /// it fits the channel is checked where a cell or an inflow uses it).
    pub(super) fn validate_cell_types(&self) -> Check {
        let plain = CellSpec::default();
        for (k, c) in self.cell_types.iter().enumerate() {
            let at = |(name, msg): (String, String)| (format!("cell_types[{k}].{name}"), msg);
            check_name(&c.name).map_err(at)?;
            if self.cell_types[..k].iter().any(|o| o.name == c.name) {
                return Err(at((
                    "name".into(),
                    format!("{:?} is defined twice", c.name),
                )));
            }
            if !c.cell_type.is_empty() {
                return Err(at((
                    "cell_type".into(),
                    "a cell type does not refer to another; write its constants out".into(),
                )));
            }
            if c.center_m != plain.center_m || c.normal != plain.normal {
                let key = if c.center_m != plain.center_m {
                    "center_m"
                } else {
                    "normal"
                };
                return Err(at((
                    key.into(),
                    "a cell type has no position; place cells in [[cells]]".into(),
                )));
            }
            check_cell(c).map_err(at)?;
        }
        Ok(())
    }

    /// One `[[cells]]` entry: no name; a type that exists and no constants of its own beside
    /// it; its constants (its own or its type's) in range. Keys without `cells[k].`.
    fn check_cell_entry(&self, c: &CellSpec) -> Check {
        if !c.name.is_empty() {
            return fail(
                "name",
                "a cell has no name; name cell types in [[cell_types]] and refer to them with cell_type",
            );
        }
        if c.cell_type.is_empty() {
            return check_cell(c);
        }
        let Some(kind) = self.cell_type(&c.cell_type) else {
            return fail(
                "cell_type",
                format!(
                    "unknown cell type {:?}; known: {}",
                    c.cell_type,
                    self.cell_type_names().join(", ")
                ),
            );
        };
        if let Some(key) = c.first_model_key_set() {
            return fail(
                key,
                format!(
                    "a cell of cell_type {:?} takes that type's constants; set them in its [[cell_types]] entry",
                    c.cell_type
                ),
            );
        }
        let cell = c.of_type(&kind);
        check_cell(&cell)?;
        self.check_fits_height(&cell, "cell_type")
    }

    /// Whether a cell of `kind` fits between the plates: its extent across them at the
    /// thinnest (a sphere's diameter, a disc's thickness) with its nodes; an error names `key`.
    pub(super) fn check_fits_height(&self, kind: &CellSpec, key: &str) -> Check {
        let tall = kind.cell_shape().thickness_m() + kind.spacing_m;
        let room = self.channel.height_m;
        if tall > room {
            return fail(
                key,
                format!(
                    "a cell of type {:?} with its nodes ({} m) is taller than the channel ({} m)",
                    kind.name,
                    show(tall),
                    show(room)
                ),
            );
        }
        Ok(())
    }

    /// `[[cells]]`: constants in range, a unit normal, and every node inside the channel and
    /// clear of the other cells' nodes.
    pub(super) fn validate_cells(&self) -> Check {
        for (k, c) in self.cells.iter().enumerate() {
            self.check_cell_entry(c)
                .map_err(|(name, msg)| (format!("cells[{k}].{name}"), msg))?;
        }
        let walls = self.walls();
        let half_len = 0.5 * self.channel.length_m;
        let bodies = self.cell_bodies();
        for (k, b) in bodies.iter().enumerate() {
            let r = b.species.radius_m;
            if let Some(p) = b
                .nodes
                .iter()
                .find(|p| walls.overlap(r, **p) > 0.0 || p.y.abs() > half_len)
            {
                return fail(
                    format!("cells[{k}].center_m"),
                    format!(
                        "the cell does not fit the channel there: its node at {:?} m lies in a wall or beyond an end",
                        p.to_array()
                    ),
                );
            }
            for (j, other) in bodies[..k].iter().enumerate() {
                let reach = r + other.species.radius_m;
                if b.nodes
                    .iter()
                    .any(|p| other.nodes.iter().any(|q| (*p - *q).length() < reach))
                {
                    return fail(
                        format!("cells[{k}].center_m"),
                        format!("the cell overlaps cells[{j}]"),
                    );
                }
            }
        }
        Ok(())
    }
}
