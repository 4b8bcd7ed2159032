//! Splitting a CARE into independent blocks.
//!
//! Permuting states and inputs so that `A`, `B`, `Q` and `R` become block
//! diagonal with matching blocks splits the CARE exactly: the stabilizing
//! solution is unique, and the block-diagonal matrix made of the blocks'
//! stabilizing solutions satisfies the whole equation and is stabilizing, so
//! it is that solution. The blocks are the connected components of the
//! coupling graph whose nodes are the states and inputs: states `i, j` are
//! joined when `A[i][j]`, `A[j][i]` or `Q[i][j]` is nonzero, state `i` and
//! input `k` when `B[i][k]` is, inputs `k, l` when `R[k][l]` is. Zero tests
//! are exact, so the zero blocks of `P` and `K` come out exactly zero.

use super::dense::{MMAX, NTOTAL};
use nalgebra::{RealField, SMatrix};

// 20 nodes: the masks fit a u32.
const NODES: usize = NTOTAL + MMAX;

/// Block index of every state and input; blocks are numbered in order of
/// their lowest state (then input) index.
pub(super) struct Partition {
    pub count: usize,
    pub state: [u8; NTOTAL],
    pub input: [u8; MMAX],
}

/// Calls `f` with the index of every set bit of `mask` below `NODES`.
fn for_each_bit(mut mask: u32, mut f: impl FnMut(usize)) {
    for _ in 0..NODES {
        if mask == 0 {
            break;
        }
        let u = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        if u < NODES {
            f(u);
        }
    }
}

/// The coupling components of `(A, B, Q, R)`; a single block when
/// `decouple` is false.
pub(super) fn partition<T: RealField + Copy, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    decouple: bool,
) -> Partition {
    // Adjacency as bit masks over the NODES nodes, built branch-free from
    // the column-major storage: `adj[j]` holds the nonzero rows of column
    // `j`. Entry (i, j) joins i and j both ways; rather than scattering bit
    // j into every row node (a loop over the set bits of every column), the
    // search below follows each edge in both directions.
    let mut adj = [0u32; NODES];
    let z = T::zero();
    let mut link = |col: &[T], j: usize, row0: usize| {
        let mut mask = 0u32;
        for (i, &v) in col.iter().enumerate() {
            mask |= u32::from(v != z) << (row0 + i);
        }
        adj[j] |= mask;
    };
    for m in [a, q] {
        for (j, col) in m.as_slice().chunks_exact(N).enumerate() {
            link(col, j, 0);
        }
    }
    for (k, col) in b.as_slice().chunks_exact(N).enumerate() {
        link(col, NTOTAL + k, 0);
    }
    for (l, col) in r.as_slice().chunks_exact(M).enumerate() {
        link(col, NTOTAL + l, NTOTAL);
    }
    let nodes: u32 = ((1u32 << N) - 1) | (((1u32 << M) - 1) << NTOTAL);
    if !decouple {
        adj = [nodes; NODES];
    }
    let mut out = Partition {
        count: 0,
        state: [0; NTOTAL],
        input: [0; MMAX],
    };
    let mut seen = 0u32;
    let mut count = 0usize;
    for v in 0..NODES {
        if nodes & (1 << v) == 0 || seen & (1 << v) != 0 {
            continue;
        }
        let mut comp = 1u32 << v;
        let mut frontier = comp;
        for _ in 0..NODES {
            // Out of the frontier along its columns, and into it from every
            // node whose column reaches it.
            let mut next = 0u32;
            for_each_bit(frontier, |u| next |= adj[u]);
            for (w, &col) in adj.iter().enumerate() {
                next |= u32::from(col & frontier != 0) << w;
            }
            next &= nodes & !comp;
            if next == 0 {
                break;
            }
            comp |= next;
            frontier = next;
        }
        seen |= comp;
        let label = count as u8;
        for_each_bit(comp, |u| {
            if u < NTOTAL {
                out.state[u] = label;
            } else {
                out.input[u - NTOTAL] = label;
            }
        });
        count += 1;
    }
    out.count = count;
    out
}
