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

use super::dense::{MMAX, NMAX};
use nalgebra::{RealField, SMatrix};

const NODES: usize = NMAX + MMAX;

/// Block index of every state and input; blocks are numbered in order of
/// their lowest state (then input) index.
pub(super) struct Partition {
    pub count: usize,
    pub state: [u8; NMAX],
    pub input: [u8; MMAX],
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
    // Adjacency as bit masks over the NODES nodes, then a breadth-first
    // search per component on whole masks: at most NODES rounds each.
    let mut adj = [0u32; NODES];
    let z = T::zero();
    for i in 0..N {
        let mut mask = 0u32;
        for j in 0..N {
            let nz = a[(i, j)] != z || a[(j, i)] != z || q[(i, j)] != z || q[(j, i)] != z;
            mask |= u32::from(nz) << j;
        }
        for k in 0..M {
            let nz = b[(i, k)] != z;
            mask |= u32::from(nz) << (NMAX + k);
            adj[NMAX + k] |= u32::from(nz) << i;
        }
        adj[i] |= mask;
    }
    for k in 0..M {
        for l in 0..M {
            let nz = r[(k, l)] != z || r[(l, k)] != z;
            adj[NMAX + k] |= u32::from(nz) << (NMAX + l);
        }
    }
    let nodes: u32 = ((1u32 << N) - 1) | (((1u32 << M) - 1) << NMAX);
    if !decouple {
        for a in adj.iter_mut() {
            *a = nodes;
        }
    }
    let mut out = Partition {
        count: 0,
        state: [0; NMAX],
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
            let mut next = 0u32;
            for (u, &au) in adj.iter().enumerate() {
                if frontier & (1 << u) != 0 {
                    next |= au;
                }
            }
            next &= nodes & !comp;
            if next == 0 {
                break;
            }
            comp |= next;
            frontier = next;
        }
        seen |= comp;
        for u in 0..NODES {
            if comp & (1 << u) != 0 {
                if u < NMAX {
                    out.state[u] = count as u8;
                } else {
                    out.input[u - NMAX] = count as u8;
                }
            }
        }
        count += 1;
    }
    out.count = count;
    out
}
