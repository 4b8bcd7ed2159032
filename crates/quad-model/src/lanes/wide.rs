//! The lane type of the batched steps: [`Wide`], `L` values operated on
//! lane by lane, and the 3-vector algebra on it in nalgebra's operation
//! order.

use crate::scalar::Real;
use core::ops::{Add, Div, Mul, Neg, Sub};

/// `L` values, one per lane; arithmetic is lane by lane (each lane
/// rounded as the scalar operation rounds it, so code written on `Wide`
/// in the scalar code's order gives each lane the scalar code's bits).
/// quad-control's batched rate loop and allocator use it too.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wide<T, const L: usize>(pub [T; L]);

impl<T: Real, const L: usize> Wide<T, L> {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: T) -> Self {
        Self([x; L])
    }
    /// `f` of each lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(T) -> T) -> Self {
        let mut o = self.0;
        for v in o.iter_mut() {
            *v = f(*v);
        }
        Self(o)
    }
    /// `f` of each lane of `self` and `b`.
    #[inline(always)]
    pub fn zip(self, b: Self, f: impl Fn(T, T) -> T) -> Self {
        let mut o = self.0;
        for (v, b) in o.iter_mut().zip(b.0) {
            *v = f(*v, b);
        }
        Self(o)
    }
    /// `self` where `on`, else `other`.
    #[inline(always)]
    pub fn select(self, on: &[bool; L], other: Self) -> Self {
        // Every lane on (the usual case: all drag terms or all lags
        // present): `self` without the blend.
        if all_on(on) {
            return self;
        }
        // None (the usual case of the rarer terms, e.g. the rate loop's
        // saturated axes): `other`.
        if !any_on(on) {
            return other;
        }
        // A blend of the two, not a store of the lanes that are on (a
        // masked store, read back lane by lane, stalled the loads after it).
        let mut o = self.0;
        for ((v, &x), &b) in o.iter_mut().zip(&other.0).zip(on) {
            *v = if b { *v } else { x };
        }
        Self(o)
    }
}

/// Whether every lane of `on` is on, without a branch per lane (a
/// short-circuit `all` compiled to a loop of byte tests).
#[inline(always)]
pub fn all_on<const L: usize>(on: &[bool; L]) -> bool {
    on.iter().fold(true, |a, &b| a & b)
}

/// Whether any lane of `on` is on, without a branch per lane.
#[inline(always)]
pub fn any_on<const L: usize>(on: &[bool; L]) -> bool {
    on.iter().fold(false, |a, &b| a | b)
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<T: Real, const L: usize> $tr for Wide<T, L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: Self) -> Self {
                self.zip(b, |x, y| x $op y)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<T: Real, const L: usize> Neg for Wide<T, L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|x| -x)
    }
}

/// A 3-vector of lanes.
pub type V3<T, const L: usize> = [Wide<T, L>; 3];
/// Column-major, as nalgebra stores it: `m[col][row]`.
pub type M3<T, const L: usize> = [V3<T, L>; 3];

/// `m x` with nalgebra's `gemv` order ([`crate::scalar::mat_vec`]).
#[inline(always)]
pub fn mat_vec<T: Real, const L: usize>(m: &M3<T, L>, x: &V3<T, L>) -> V3<T, L> {
    let mut y = [m[0][0] * x[0], m[0][1] * x[0], m[0][2] * x[0]];
    for j in 1..3 {
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = m[j][i] * x[j] + *yi;
        }
    }
    y
}

/// `m' x` as nalgebra's `m.transpose() * x`.
#[inline(always)]
pub(super) fn tr_mat_vec<T: Real, const L: usize>(m: &M3<T, L>, x: &V3<T, L>) -> V3<T, L> {
    let t = [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ];
    mat_vec(&t, x)
}

/// nalgebra's `a.cross(&b)`.
#[inline(always)]
pub fn cross<T: Real, const L: usize>(a: &V3<T, L>, b: &V3<T, L>) -> V3<T, L> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
