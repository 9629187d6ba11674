//! The implicit system of one large cluster (a cell's membrane, a cell pressed onto chains, a
//! long chain) by a sparse Cholesky factorisation (faer, fill-reducing AMD ordering): the
//! sparse part S = D − c·J_pairs with the low-rank terms of few particles (a hinge's bending,
//! a triangle's area), and the cluster's low-rank terms over many particles (a cell's area
//! and volume constraints, dense over its nodes) by the Woodbury identity
//! (S + U·W·Uᵀ)⁻¹ b = y − Z·(W⁻¹ + Uᵀ·Z)⁻¹·Uᵀ·y with y = S⁻¹ b, Z = S⁻¹ U.

use super::cluster::{Cluster, NotPositiveDefinite};
use super::near::Jacobian;
use faer::prelude::Solve;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Mat, Side};
use glam::{DMat3, DVec3};

/// 3×3 blocks of a symmetric matrix, lower triangle: (block column, block row ≥ column, block).
type Blocks = Vec<(u32, u32, DMat3)>;

/// Adds block `m` at block row `li`, block column `lj` (li ≥ lj) to `t`.
fn push_block(t: &mut Blocks, li: usize, lj: usize, m: DMat3) {
    t.push((lj as u32, li as u32, m));
}

/// The lower triangle of the matrix of `blocks` (duplicates summed) in compressed columns.
fn to_csc(blocks: &mut Blocks, n_blocks: usize) -> (SymbolicSparseColMat<usize>, Vec<f64>) {
    blocks.sort_unstable_by_key(|&(c, r, _)| (c, r));
    let mut merged: Blocks = Vec::with_capacity(blocks.len());
    for &(c, r, m) in blocks.iter() {
        match merged.last_mut() {
            Some(last) if (last.0, last.1) == (c, r) => last.2 += m,
            _ => merged.push((c, r, m)),
        }
    }
    let (mut col_ptr, mut row_idx, mut values) = (vec![0usize], Vec::new(), Vec::new());
    let mut start = 0;
    for bc in 0..n_blocks as u32 {
        let end = start + merged[start..].iter().take_while(|b| b.0 == bc).count();
        for cc in 0..3 {
            let col = 3 * bc as usize + cc;
            for &(_, br, m) in &merged[start..end] {
                for rr in 0..3 {
                    let row = 3 * br as usize + rr;
                    if row >= col {
                        row_idx.push(row);
                        values.push(m.col(cc)[rr]);
                    }
                }
            }
            col_ptr.push(row_idx.len());
        }
        start = end;
    }
    let n = 3 * n_blocks;
    let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
    (symbolic, values)
}

/// Low-rank terms over at most this many particles go into the sparse matrix.
const LOCAL_TERM: usize = 8;

/// A low-rank term w·u·uᵀ: its weight and its entries (particle index, component of u).
type Term<'a> = (f64, &'a [(u32, DVec3)]);

/// The low-rank terms of the cluster (w > 0).
fn cluster_terms<'a>(jac: &'a Jacobian, members: &[u32], local: &[usize]) -> Vec<Term<'a>> {
    let in_cluster = |i: u32| members.get(local[i as usize]) == Some(&i);
    jac.low_rank
        .terms()
        .filter(|(w, u)| *w > 0.0 && u.first().is_some_and(|&(i, _)| in_cluster(i)))
        .collect()
}

/// Adds c·w·u·uᵀ of the local low-rank `terms` to `t` (lower triangle).
fn push_local_terms(t: &mut Blocks, terms: &[Term<'_>], c: f64, local: &[usize]) {
    for &(w, u) in terms {
        for &(i, ui) in u {
            for &(j, uj) in u {
                let (li, lj) = (local[i as usize], local[j as usize]);
                if li >= lj {
                    push_block(t, li, lj, c * w * super::near::outer(ui, uj));
                }
            }
        }
    }
}

/// The low-rank `terms` of a cluster of `k` particles as the columns of U (one per term, in
/// local coordinates) and their weights c·w_k.
fn low_rank_columns(terms: &[Term<'_>], c: f64, k: usize, local: &[usize]) -> (Mat<f64>, Vec<f64>) {
    let mut u_mat = Mat::<f64>::zeros(3 * k, terms.len());
    for (q, (_, u)) in terms.iter().enumerate() {
        for &(i, ui) in *u {
            for row in 0..3 {
                u_mat[(3 * local[i as usize] + row, q)] += ui[row];
            }
        }
    }
    (u_mat, terms.iter().map(|(w, _)| c * w).collect())
}

/// Solves the symmetric form (D − c·J) x = D·rhs of one cluster; the solution per member, m.
pub fn solve(cluster: &Cluster<'_>) -> Result<Vec<DVec3>, NotPositiveDefinite> {
    let Cluster {
        jac,
        c,
        members,
        local,
        ..
    } = *cluster;
    let (scale, rhs, pairs) = (cluster.scale, cluster.rhs, cluster.pairs);
    let k = members.len();
    let mut t = Blocks::with_capacity(k + 3 * pairs.len());
    for (li, &i) in members.iter().enumerate() {
        let d =
            DMat3::from_diagonal(DVec3::splat(scale[i as usize])) - c * jac.diagonal[i as usize];
        push_block(&mut t, li, li, d);
    }
    for &p in pairs {
        let (i, j, kb) = jac.pairs[p];
        let (li, lj) = (local[i as usize], local[j as usize]);
        push_block(&mut t, li, li, -c * kb);
        push_block(&mut t, lj, lj, -c * kb);
        push_block(&mut t, li.max(lj), li.min(lj), c * kb);
    }
    let (local_terms, global_terms): (Vec<_>, Vec<_>) = cluster_terms(jac, members, local)
        .into_iter()
        .partition(|(_, u)| u.len() <= LOCAL_TERM);
    push_local_terms(&mut t, &local_terms, c, local);
    let (symbolic, values) = to_csc(&mut t, k);
    let s = SparseColMatRef::new(symbolic.as_ref(), &values);
    let llt = s
        .sp_cholesky(Side::Lower)
        .map_err(|_| NotPositiveDefinite)?;
    let b = Mat::<f64>::from_fn(3 * k, 1, |r, _| {
        let i = members[r / 3] as usize;
        scale[i] * rhs[i][r % 3]
    });
    let mut x = llt.solve(&b);
    let (u, weights) = low_rank_columns(&global_terms, c, k, local);
    if !weights.is_empty() {
        // Woodbury: x = y − Z·(W⁻¹ + Uᵀ Z)⁻¹·Uᵀ y.
        let z = llt.solve(&u);
        let mut small = u.transpose() * &z;
        for (q, w) in weights.iter().enumerate() {
            small[(q, q)] += 1.0 / w;
        }
        let uy = u.transpose() * &x;
        let coeff = small.llt(Side::Lower).map_err(|_| NotPositiveDefinite)?;
        x -= &z * coeff.solve(&uy);
    }
    Ok((0..k)
        .map(|li| DVec3::new(x[(3 * li, 0)], x[(3 * li + 1, 0)], x[(3 * li + 2, 0)]))
        .collect())
}
