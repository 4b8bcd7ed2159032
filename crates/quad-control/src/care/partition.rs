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
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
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

#[cfg(test)]
mod tests {
    use super::*;
    use quad_testkit::rng::Rng;

    /// The components by a union-find over every nonzero entry (both
    /// directions at once), as a label per node in order of first
    /// appearance, like `partition`'s.
    fn reference<const N: usize, const M: usize>(
        a: &SMatrix<f64, N, N>,
        b: &SMatrix<f64, N, M>,
        q: &SMatrix<f64, N, N>,
        r: &SMatrix<f64, M, M>,
    ) -> ([u8; N], [u8; M]) {
        let mut root: [usize; NODES] = core::array::from_fn(|i| i);
        fn find(root: &mut [usize; NODES], mut x: usize) -> usize {
            while root[x] != x {
                x = root[x];
            }
            x
        }
        let mut join = |x: usize, y: usize| {
            let (rx, ry) = (find(&mut root, x), find(&mut root, y));
            root[rx.max(ry)] = rx.min(ry);
        };
        for i in 0..N {
            for j in 0..N {
                if a[(i, j)] != 0.0 || q[(i, j)] != 0.0 {
                    join(i, j);
                }
            }
            for k in 0..M {
                if b[(i, k)] != 0.0 {
                    join(i, NTOTAL + k);
                }
            }
        }
        for k in 0..M {
            for l in 0..M {
                if r[(k, l)] != 0.0 {
                    join(NTOTAL + k, NTOTAL + l);
                }
            }
        }
        // Labels in order of the lowest state, then input, of a component.
        let mut label = [u8::MAX; NODES];
        let mut count = 0u8;
        let order = (0..N).chain(NTOTAL..NTOTAL + M);
        let mut roots = [usize::MAX; NODES];
        for v in order {
            let rv = find(&mut root, v);
            if roots[rv] == usize::MAX {
                roots[rv] = count as usize;
                count += 1;
            }
            label[v] = roots[rv] as u8;
        }
        (
            core::array::from_fn(|i| label[i]),
            core::array::from_fn(|k| label[NTOTAL + k]),
        )
    }

    /// Random sparse patterns, most entries of `A` one-directional (as in
    /// the chains of a hover linearization, where only the search's reverse
    /// step joins a state to the one driving it): the components equal a
    /// union-find's over the same entries.
    #[test]
    fn components_match_a_union_find() {
        let mut rng = Rng::new(0x9a27_0000_0001);
        for case in 0..300 {
            let density = [0.03, 0.08, 0.15][case % 3];
            let draw = |rng: &mut Rng| if rng.unit() < density { 1.0 } else { 0.0 };
            let a = SMatrix::<f64, 12, 12>::from_fn(|_, _| draw(&mut rng));
            let q = SMatrix::<f64, 12, 12>::from_diagonal(&nalgebra::SVector::from_fn(|_, _| {
                draw(&mut rng)
            }));
            let b = SMatrix::<f64, 12, 4>::from_fn(|_, _| draw(&mut rng));
            let r = SMatrix::<f64, 4, 4>::identity();
            let p = partition(&a, &b, &q, &r, true);
            let (states, inputs) = reference(&a, &b, &q, &r);
            assert_eq!(&p.state[..12], &states[..], "case {case}");
            assert_eq!(&p.input[..4], &inputs[..], "case {case}");
            let count = states
                .iter()
                .chain(&inputs)
                .map(|&l| l + 1)
                .max()
                .unwrap_or(0);
            assert_eq!(p.count, usize::from(count), "case {case}");
        }
    }
}
