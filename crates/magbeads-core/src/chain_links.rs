//! What makes beads one chain and a chain a post: the link distance and the spanning test,
//! shared by the analysis (chains, `spanning_chains`) and the drag models (posts), which must
//! agree on them. A leaf: it imports nothing of the crate.

use glam::DVec3;

/// Centre distance (in radii of two equal beads) below which two beads belong to one chain.
pub const CHAIN_LINK_RADII: f64 = 2.1;

/// Whether the particles `members` at `pos` of radii `radius` (m) reach both walls at
/// ±`half_height` (m), each within a tenth of its radius: a chain that spans the height.
pub fn spans_height(members: &[usize], pos: &[DVec3], radius: &[f64], half_height: f64) -> bool {
    let touches = |wall: f64| {
        members.iter().any(|&i| {
            let a = radius[i];
            if wall < 0.0 {
                pos[i].z - a <= wall + 0.1 * a
            } else {
                pos[i].z + a >= wall - 0.1 * a
            }
        })
    };
    touches(-half_height) && touches(half_height)
}
