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

fn find(parent: &mut [u8; NODES], mut x: usize) -> usize {
    // Path halving; a tree over NODES nodes is never deeper than NODES.
    for _ in 0..NODES {
        let p = usize::from(parent[x]);
        if p == x {
            break;
        }
        let gp = parent[p];
        parent[x] = gp;
        x = usize::from(gp);
    }
    x
}

fn union(parent: &mut [u8; NODES], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    // The smaller root wins, so a root is always its component's lowest node.
    if ra < rb {
        parent[rb] = ra as u8;
    } else if rb < ra {
        parent[ra] = rb as u8;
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
    let mut parent = [0u8; NODES];
    for (i, p) in parent.iter_mut().enumerate() {
        *p = if decouple { i as u8 } else { 0 };
    }
    if decouple {
        let z = T::zero();
        // Nonzero patterns first, as bit masks built without branches, so
        // that the unions only visit the few nonzeros.
        let mut rows = [0u32; NMAX];
        for i in 0..N {
            let mut mask = 0u32;
            for j in 0..N {
                let nz = a[(i, j)] != z || a[(j, i)] != z || q[(i, j)] != z || q[(j, i)] != z;
                mask |= u32::from(nz) << j;
            }
            for k in 0..M {
                mask |= u32::from(b[(i, k)] != z) << (NMAX + k);
            }
            rows[i] = mask & !(1 << i);
        }
        for (i, &mask) in rows[..N].iter().enumerate() {
            for v in 0..NODES {
                if mask & (1 << v) != 0 {
                    union(&mut parent, i, v);
                }
            }
        }
        for k in 0..M {
            for l in 0..M {
                if k != l && r[(k, l)] != z {
                    union(&mut parent, NMAX + k, NMAX + l);
                }
            }
        }
    }
    let mut label = [u8::MAX; NODES];
    let mut count = 0usize;
    let mut out = Partition {
        count: 0,
        state: [0; NMAX],
        input: [0; MMAX],
    };
    let nodes = (0..N).chain(NMAX..NMAX + M);
    for v in nodes {
        let root = find(&mut parent, v);
        if label[root] == u8::MAX {
            label[root] = count as u8;
            count += 1;
        }
        if v < NMAX {
            out.state[v] = label[root];
        } else {
            out.input[v - NMAX] = label[root];
        }
    }
    out.count = count;
    out
}
