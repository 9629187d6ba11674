//! The linear system of a linearly implicit (Rosenbrock–Euler) overdamped step,
//! (I − C·J) Δ = dt · v with C = diag(c_i), c_i = dt/ζ_i the mobility of each particle over
//! the step, solved in the symmetric form (D − c·J) Δ = D·dt·v with c the largest c_i and
//! D = diag(c/c_i) (the force balance ζΔ/dt = ζv + JΔ times c/dt; D = I when all particles
//! have one mobility).
//! J couples only particles in contact, bonded, close enough to be stiff at the step, or held by
//! one global constraint (its dense low-rank part), so the system splits into independent
//! blocks, one per connected cluster (chains, cells):
//! each is solved by a dense Cholesky factorisation (nalgebra), the clusters in parallel;
//! clusters larger than [`DENSE_LIMIT`] particles by a sparse Cholesky factorisation
//! (`sparse_cluster.rs`, faer). Where a large cluster's sparse part is indefinite, the whole
//! system falls back to conjugate gradients preconditioned with the inverse 3×3 diagonal
//! blocks (block Jacobi).
//! The matrix is symmetric; it is positive definite exactly when dt resolves every unstable
//! mode of the near field (dt·λ/ζ < 1 for all eigenvalues λ > 0 of J). Negative curvature is
//! reported, and the step controller then shrinks dt.

use super::cluster::Cluster;
pub use super::cluster::NotPositiveDefinite;
use super::near::Jacobian;
use super::sparse_cluster;
use crate::union_find::{find, union};
use glam::DVec3;
use rayon::prelude::*;

/// Largest cluster (particles) solved by a dense factorisation.
pub const DENSE_LIMIT: usize = 150;

/// Scratch vectors of the solver, allocated once.
#[derive(Clone, Debug, Default)]
pub struct CgWorkspace {
    r: Vec<DVec3>,
    z: Vec<DVec3>,
    p: Vec<DVec3>,
    ap: Vec<DVec3>,
    jp: Vec<DVec3>,
    diag: Vec<glam::DMat3>,
    parent: Vec<usize>,
    members: Vec<Vec<u32>>,
    local: Vec<usize>,
    block_pairs: Vec<Vec<usize>>,
    scale: Vec<f64>,
    cache: ClusterCache,
}

/// A cluster's solution, and the inputs it was solved from where the cache keeps it.
type Solved = (Vec<DVec3>, Option<Vec<f64>>);

/// Clusters of more particles than this keep their solution for the next solve.
const CACHED_CLUSTER: usize = 32;

/// The solutions of the last solve's larger clusters with everything they were solved from:
/// the solves of one step repeat while its set of closing contacts changes, and a cluster whose
/// inputs are bit for bit the same as the last time gets the same solution without a
/// factorisation.
#[derive(Clone, Debug, Default)]
struct ClusterCache {
    /// By the cluster's first particle: its inputs and its solution.
    entries: std::collections::HashMap<u32, (Vec<f64>, Vec<DVec3>)>,
}

impl ClusterCache {
    fn clear(&mut self) {
        self.entries.clear();
    }

    fn insert(&mut self, first: u32, inputs: Vec<f64>, solution: Vec<DVec3>) {
        self.entries.insert(first, (inputs, solution));
    }

    /// The solution of the cluster starting at particle `first` if it was solved from `inputs`
    /// (the same bits: a resumed run, which starts with an empty cache, solves it the same).
    fn get(&self, first: u32, inputs: &[f64]) -> Option<&[DVec3]> {
        let (known, x) = self.entries.get(&first)?;
        let same = known.len() == inputs.len()
            && known
                .iter()
                .zip(inputs)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        same.then_some(x.as_slice())
    }
}

/// Everything the solution of one cluster depends on, flattened: c, per member its index,
/// scale, right-hand side and diagonal block, per pair its particles and block, per low-rank
/// term in the cluster its weight and entries.
fn cluster_inputs(cluster: &Cluster<'_>) -> Vec<f64> {
    let (jac, members, local) = (cluster.jac, cluster.members, cluster.local);
    let (c, scale, rhs, pairs) = (cluster.c, cluster.scale, cluster.rhs, cluster.pairs);
    let mut out = Vec::with_capacity(1 + 14 * members.len() + 11 * pairs.len());
    out.push(c);
    for &i in members {
        let iu = i as usize;
        out.extend([i as f64, scale[iu]]);
        out.extend(rhs[iu].to_array());
        out.extend(jac.diagonal[iu].to_cols_array());
    }
    for &p in pairs {
        let (i, j, k) = jac.pairs[p];
        out.extend([i as f64, j as f64]);
        out.extend(k.to_cols_array());
    }
    for (w, u) in jac.low_rank.terms() {
        if u.first()
            .is_some_and(|&(i, _)| members.get(local[i as usize]) == Some(&i))
        {
            out.push(w);
            for &(i, ui) in u {
                out.push(i as f64);
                out.extend(ui.to_array());
            }
        }
    }
    out
}

/// Solves (I − C·J) x = rhs, C = diag(`mobility`) (dt/ζ_i, m/N), cluster by cluster: dense
/// Cholesky for clusters up to [`DENSE_LIMIT`] particles, sparse Cholesky for larger ones,
/// conjugate gradients (on the whole system, to `tol`, at most `max_iter` iterations) where a
/// sparse part is indefinite. Returns the CG iterations used (0 for direct solves).
pub fn solve_blocks(
    jac: &Jacobian,
    c: &[f64],
    rhs: &[DVec3],
    x: &mut Vec<DVec3>,
    ws: &mut CgWorkspace,
    tol: f64,
    max_iter: usize,
) -> Result<usize, NotPositiveDefinite> {
    let n = rhs.len();
    find_clusters(jac, n, ws);
    let mut scale = std::mem::take(&mut ws.scale);
    let c_ref = scales(c, &mut scale);
    for b in ws.block_pairs.iter_mut() {
        b.clear();
    }
    ws.block_pairs.resize(n, Vec::new());
    for (p, &(i, _, _)) in jac.pairs.iter().enumerate() {
        let r = find(&mut ws.parent, i as usize);
        ws.block_pairs[r].push(p);
    }
    x.clear();
    x.resize(n, DVec3::ZERO);
    let roots: Vec<usize> = (0..n).filter(|&r| !ws.members[r].is_empty()).collect();
    let wsr = &*ws;
    let solutions: Result<Vec<Solved>, _> = roots
        .par_iter()
        .map(|&root| {
            let cluster = Cluster {
                jac,
                c: c_ref,
                scale: &scale,
                rhs,
                members: &wsr.members[root],
                pairs: &wsr.block_pairs[root],
                local: &wsr.local,
            };
            let members = cluster.members;
            let key = (members.len() > CACHED_CLUSTER).then(|| cluster_inputs(&cluster));
            if let Some(hit) = key.as_ref().and_then(|k| wsr.cache.get(members[0], k)) {
                return Ok((hit.to_vec(), key));
            }
            let solved = if members.len() > DENSE_LIMIT {
                sparse_cluster::solve(&cluster)
            } else {
                solve_cluster(&cluster)
            };
            solved.map(|x| (x, key))
        })
        .collect();
    ws.scale = scale;
    ws.cache.clear();
    let solutions: Result<Vec<Vec<DVec3>>, _> = solutions.map(|all| {
        (roots.iter().zip(all))
            .map(|(&root, (x, key))| {
                if let Some(key) = key {
                    ws.cache.insert(ws.members[root][0], key, x.clone());
                }
                x
            })
            .collect()
    });
    let solutions = match solutions {
        Ok(s) => s,
        // A large cluster whose sparse part alone is indefinite may still be positive
        // definite with its low-rank terms: conjugate gradients on the whole system decide.
        Err(_) if ws.members.iter().any(|m| m.len() > DENSE_LIMIT) => {
            x.clear();
            return solve(jac, c, rhs, x, ws, tol, max_iter);
        }
        Err(e) => return Err(e),
    };
    for (root, sol) in roots.iter().zip(solutions) {
        for (&i, v) in ws.members[*root].iter().zip(sol) {
            x[i as usize] = v;
        }
    }
    Ok(0)
}

/// Fills `ws.members` (per root, the particles of its cluster), `ws.local` (each particle's
/// position among them) and `ws.parent`: the clusters that the pairs and the low-rank terms of
/// `jac` join among `n` particles.
fn find_clusters(jac: &Jacobian, n: usize, ws: &mut CgWorkspace) {
    ws.parent.clear();
    ws.parent.extend(0..n);
    for &(i, j, _) in &jac.pairs {
        union(&mut ws.parent, i as usize, j as usize);
    }
    for (_, u) in jac.low_rank.terms() {
        for w in u.windows(2) {
            union(&mut ws.parent, w[0].0 as usize, w[1].0 as usize);
        }
    }
    for m in ws.members.iter_mut() {
        m.clear();
    }
    ws.members.resize(n, Vec::new());
    ws.local.clear();
    ws.local.resize(n, 0);
    for i in 0..n {
        let r = find(&mut ws.parent, i);
        ws.local[i] = ws.members[r].len();
        ws.members[r].push(i as u32);
    }
}

/// The reference mobility c = max c_i and the row scales D_i = c/c_i of the symmetric form.
fn scales(mobility: &[f64], scale: &mut Vec<f64>) -> f64 {
    let c = mobility.iter().copied().fold(0.0, f64::max);
    scale.clear();
    scale.extend(mobility.iter().map(|ci| c / ci));
    c
}

/// Inverse of the 3×3 block D_i·I − c·d, or an error if it is not positive definite (leading
/// minors).
fn inverse_spd_block(
    scale: f64,
    c: f64,
    d: glam::DMat3,
) -> Result<glam::DMat3, NotPositiveDefinite> {
    let a = glam::DMat3::from_diagonal(DVec3::splat(scale)) - c * d;
    let minor2 = a.x_axis.x * a.y_axis.y - a.y_axis.x * a.x_axis.y;
    if a.x_axis.x <= 0.0 || minor2 <= 0.0 || a.determinant() <= 0.0 {
        return Err(NotPositiveDefinite);
    }
    Ok(a.inverse())
}

/// Dense Cholesky solve of one cluster: `members` (bead indices), `pairs` (indices into
/// `jac.pairs`), `local[i]` the position of bead i among its cluster's members.
fn solve_cluster(cluster: &Cluster<'_>) -> Result<Vec<DVec3>, NotPositiveDefinite> {
    let Cluster {
        jac,
        c,
        scale,
        rhs,
        members,
        pairs,
        local,
    } = *cluster;
    let k = members.len();
    if k == 1 {
        let i = members[0] as usize;
        return Ok(vec![
            inverse_spd_block(scale[i], c, jac.diagonal[i])? * (scale[i] * rhs[i]),
        ]);
    }
    let mut a = nalgebra::DMatrix::<f64>::zeros(3 * k, 3 * k);
    for (li, &i) in members.iter().enumerate() {
        let d = jac.diagonal[i as usize];
        for (col, axis) in [d.x_axis, d.y_axis, d.z_axis].iter().enumerate() {
            a[(3 * li + col, 3 * li + col)] = scale[i as usize];
            for row in 0..3 {
                a[(3 * li + row, 3 * li + col)] -= c * axis[row];
            }
        }
    }
    for (weight, u) in jac.low_rank.terms() {
        // A term lies in one cluster: take it if its first particle is a member here.
        let Some(&(first, _)) = u.first() else {
            continue;
        };
        if members.get(local[first as usize]) != Some(&first) {
            continue;
        }
        for &(i, ui) in u {
            for &(j, uj) in u {
                let (li, lj) = (local[i as usize], local[j as usize]);
                for row in 0..3 {
                    for col in 0..3 {
                        a[(3 * li + row, 3 * lj + col)] += c * weight * ui[row] * uj[col];
                    }
                }
            }
        }
    }
    for &p in pairs {
        let (i, j, kb) = jac.pairs[p];
        let (li, lj) = (local[i as usize], local[j as usize]);
        for (col, axis) in [kb.x_axis, kb.y_axis, kb.z_axis].iter().enumerate() {
            for row in 0..3 {
                let v = c * axis[row];
                a[(3 * li + row, 3 * li + col)] -= v;
                a[(3 * lj + row, 3 * lj + col)] -= v;
                a[(3 * li + row, 3 * lj + col)] += v;
                a[(3 * lj + row, 3 * li + col)] += v;
            }
        }
    }
    let mut b = nalgebra::DVector::<f64>::zeros(3 * k);
    for (li, &i) in members.iter().enumerate() {
        for row in 0..3 {
            b[3 * li + row] = scale[i as usize] * rhs[i as usize][row];
        }
    }
    let chol = nalgebra::linalg::Cholesky::new(a).ok_or(NotPositiveDefinite)?;
    let sol = chol.solve(&b);
    Ok((0..k)
        .map(|li| DVec3::new(sol[3 * li], sol[3 * li + 1], sol[3 * li + 2]))
        .collect())
}

fn dot(a: &[DVec3], b: &[DVec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.dot(*y)).sum()
}

/// Solves (I − C·J) x = rhs for x, C = diag(`c`) (dt/ζ_i, m/N), in the symmetric form
/// (D − c_max·J) x = D·rhs by conjugate gradients preconditioned with the inverse 3×3 diagonal
/// blocks, to relative residual `tol`, starting from `x` when it has one entry per particle
/// (from zero otherwise); returns the iterations used.
pub fn solve(
    jac: &Jacobian,
    c: &[f64],
    rhs: &[DVec3],
    x: &mut Vec<DVec3>,
    ws: &mut CgWorkspace,
    tol: f64,
    max_iter: usize,
) -> Result<usize, NotPositiveDefinite> {
    let n = rhs.len();
    if x.len() != n || x.iter().any(|v| !v.is_finite()) {
        x.clear();
        x.resize(n, DVec3::ZERO);
    }
    for v in [&mut ws.r, &mut ws.z, &mut ws.p, &mut ws.ap, &mut ws.jp] {
        v.clear();
        v.resize(n, DVec3::ZERO);
    }
    let c_ref = scales(c, &mut ws.scale);
    let (scale, c) = (&ws.scale, c_ref);
    jac.diagonal_blocks(&mut ws.diag);
    for (d, &si) in ws.diag.iter_mut().zip(scale) {
        // A diagonal block of a positive definite matrix is positive definite.
        *d = inverse_spd_block(si, c, *d)?;
    }
    // The right-hand side of the symmetric form, D·rhs (scratch in `ws.z` until the first
    // preconditioning overwrites it).
    for i in 0..n {
        ws.z[i] = scale[i] * rhs[i];
    }
    let norm0 = dot(&ws.z, &ws.z).sqrt();
    if norm0 == 0.0 {
        x.fill(DVec3::ZERO);
        return Ok(0);
    }
    jac.apply(x, &mut ws.jp);
    for i in 0..n {
        ws.r[i] = ws.z[i] - (scale[i] * x[i] - c * ws.jp[i]);
    }
    if dot(&ws.r, &ws.r).sqrt() <= tol * norm0 {
        return Ok(0);
    }
    for i in 0..n {
        ws.z[i] = ws.diag[i] * ws.r[i];
    }
    ws.p.copy_from_slice(&ws.z);
    let mut rz = dot(&ws.r, &ws.z);
    for it in 1..=max_iter {
        jac.apply(&ws.p, &mut ws.jp);
        for (((ap, p), jp), si) in ws.ap.iter_mut().zip(&ws.p).zip(&ws.jp).zip(scale) {
            *ap = *si * *p - c * *jp;
        }
        let pap = dot(&ws.p, &ws.ap);
        if pap <= 0.0 {
            return Err(NotPositiveDefinite);
        }
        let alpha = rz / pap;
        for ((xi, ri), (pi, api)) in x
            .iter_mut()
            .zip(ws.r.iter_mut())
            .zip(ws.p.iter().zip(&ws.ap))
        {
            *xi += alpha * *pi;
            *ri -= alpha * *api;
        }
        if dot(&ws.r, &ws.r).sqrt() <= tol * norm0 {
            return Ok(it);
        }
        for i in 0..n {
            ws.z[i] = ws.diag[i] * ws.r[i];
        }
        let rz_new = dot(&ws.r, &ws.z);
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            ws.p[i] = ws.z[i] + beta * ws.p[i];
        }
    }
    Ok(max_iter)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DMat3;

    #[test]
    fn solves_a_stiff_spring_chain_and_detects_indefiniteness() {
        // Three beads joined by stiff springs along z: (I − cJ) x = b, checked by applying the matrix.
        let mut jac = Jacobian::default();
        jac.reset(3);
        let k = DMat3::from_diagonal(DVec3::new(0.0, 0.0, -1e3));
        jac.pairs.push((0, 1, k));
        jac.pairs.push((1, 2, k));
        jac.diagonal[0] = DMat3::from_diagonal(DVec3::splat(-5.0));
        let rhs = vec![
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(-1.0, 0.5, 0.0),
            DVec3::new(0.0, 0.0, -2.0),
        ];
        let (mut x, mut ws) = (Vec::new(), CgWorkspace::default());
        // CG solves the system (checked by applying the matrix), and the dense cluster solve
        // gives the same answer.
        let mut solves_and_agrees = |jac: &Jacobian, c: &[f64]| {
            solve(jac, c, &rhs, &mut x, &mut ws, 1e-12, 100).unwrap();
            let mut jx = vec![DVec3::ZERO; 3];
            jac.apply(&x, &mut jx);
            for i in 0..3 {
                assert!((x[i] - c[i] * jx[i] - rhs[i]).length() < 1e-9);
            }
            let mut xd = Vec::new();
            solve_blocks(jac, c, &rhs, &mut xd, &mut ws, 1e-12, 100).unwrap();
            for i in 0..3 {
                assert!((xd[i] - x[i]).length() < 1e-9 * x[i].length().max(1.0));
            }
        };
        // Uniform mobility, and particles of three mobilities (a cell node beside beads).
        for c in [vec![0.1; 3], vec![0.1, 0.02, 0.5]] {
            solves_and_agrees(&jac, &c);
        }
        // A rank-one term coupling particles 0 and 2 (a global constraint).
        jac.low_rank.push(
            40.0,
            [
                (0, DVec3::new(1.0, 0.0, 0.5)),
                (2, DVec3::new(-1.0, 0.2, 0.0)),
            ],
        );
        solves_and_agrees(&jac, &[0.1, 0.02, 0.5]);
        jac.low_rank.clear();
        let (mut x, mut ws) = (Vec::new(), CgWorkspace::default());
        let c = vec![0.1; 3];
        // An attractive (unstable) mode with c·λ > 1 makes the matrix indefinite.
        jac.pairs[0].2 = DMat3::from_diagonal(DVec3::new(0.0, 0.0, 1e3));
        assert_eq!(
            solve(&jac, &c, &rhs, &mut x, &mut ws, 1e-12, 100),
            Err(NotPositiveDefinite)
        );
        assert_eq!(
            solve_blocks(&jac, &c, &rhs, &mut x, &mut ws, 1e-12, 100),
            Err(NotPositiveDefinite)
        );
    }

    #[test]
    fn a_cluster_above_the_dense_limit_is_solved_exactly_with_its_low_rank_terms() {
        // A ring of 200 particles (one cluster, above DENSE_LIMIT) joined by springs along
        // varying directions, with a hinge-like term over 4 particles and a constraint over
        // all of them: the sparse Cholesky with Woodbury solves it (checked by applying the
        // matrix) and agrees with conjugate gradients.
        let n = 2 * DENSE_LIMIT;
        let mut jac = Jacobian::default();
        jac.reset(n);
        for i in 0..n {
            let t = i as f64 * 0.37;
            let dir = DVec3::new(t.cos(), t.sin(), 0.3).normalize();
            let k = -2e3 * crate::dynamics::near::outer(dir, dir) - 50.0 * DMat3::IDENTITY;
            jac.pairs.push((i as u32, ((i + 1) % n) as u32, k));
        }
        let u = |i: usize| DVec3::new((i as f64).sin(), 1.0, (0.5 * i as f64).cos());
        jac.low_rank
            .push(300.0, (0..4).map(|i| (i as u32 + 7, u(i))));
        jac.low_rank.push(20.0, (0..n).map(|i| (i as u32, u(i))));
        let c: Vec<f64> = (0..n).map(|i| 1e-3 * (1.0 + (i % 3) as f64)).collect();
        let rhs: Vec<DVec3> = (0..n).map(|i| u(i) * (i % 5) as f64).collect();
        let mut ws = CgWorkspace::default();
        let (mut sparse, mut cg) = (Vec::new(), Vec::new());
        assert_eq!(
            solve_blocks(&jac, &c, &rhs, &mut sparse, &mut ws, 1e-13, 5000),
            Ok(0)
        );
        let iterations = solve(&jac, &c, &rhs, &mut cg, &mut ws, 1e-13, 5000).unwrap();
        assert!(iterations > 0);
        let mut jx = vec![DVec3::ZERO; n];
        jac.apply(&sparse, &mut jx);
        let scale = rhs.iter().map(|r| r.length()).fold(0.0, f64::max);
        for i in 0..n {
            assert!(
                (sparse[i] - c[i] * jx[i] - rhs[i]).length() < 1e-10 * scale,
                "row {i}"
            );
            assert!((sparse[i] - cg[i]).length() < 1e-8 * scale, "{i}");
        }
        // An attractive pair strong enough to make the step unstable is reported.
        jac.pairs[3].2 = DMat3::from_diagonal(DVec3::splat(1e5));
        assert_eq!(
            solve_blocks(&jac, &c, &rhs, &mut sparse, &mut ws, 1e-13, 5000),
            Err(NotPositiveDefinite)
        );
    }
}
