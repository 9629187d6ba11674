//! Disjoint sets over indices 0..n (path halving, union by smaller root index), shared by the
//! chain analysis and the per-cluster implicit solve.

/// Root of `i`, halving the path on the way.
pub(crate) fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Joins the sets of `i` and `j`; the smaller root index becomes the root.
pub(crate) fn union(parent: &mut [usize], i: usize, j: usize) {
    let (ri, rj) = (find(parent, i), find(parent, j));
    if ri != rj {
        parent[ri.max(rj)] = ri.min(rj);
    }
}
