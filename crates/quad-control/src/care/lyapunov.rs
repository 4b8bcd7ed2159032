//! The Lyapunov equation by the sign iteration of the closed loop: the
//! refinement's correction and the fallback certificate that the closed
//! loop is Hurwitz (steps 6-7 of the [`super`] documentation).

use super::dense::{all_finite, c, invert, matmul, norm2};
use super::sign::{piv_tol, SignCfg, SignFail, Stop};
use nalgebra::RealField;

/// Solves `F' X + X F + C = 0` for a Hurwitz `F` by the sign iteration of
/// Roberts (1980): with `E_k = F_k^-1`,
/// `F_{k+1} = (F_k / c_k + c_k E_k) / 2`,
/// `C_{k+1} = (C_k / c_k + c_k E_k' C_k E_k) / 2`;
/// `F_k -> sign(F)` and `C_k -> 2 X`.
///
/// Every iterate satisfies `F_k' X + X F_k + C_k = 0`, so once
/// `F_k = -I + E` the estimate `C_k / 2` is off by `O(||E||) ||X||`: a loose
/// `tol` still gives a correction accurate enough for a refinement step.
/// `||F_k + I||_F < 1/2` puts every eigenvalue of `F_k` inside the disc of
/// radius 1/2 about `-1`; the iteration maps each open half-plane to itself,
/// so this certifies that `F` is Hurwitz.
///
/// With `cm = None` only that certificate is computed (a third of the work).
/// On success `cm` holds `X` (symmetrized) and the result is the number of
/// steps. `Ok(None)` means the iteration settled without reaching `-I`:
/// `F` is not Hurwitz.
pub(super) fn lyapunov<T: RealField + Copy, const N: usize>(
    f: &mut [[T; N]; N],
    mut cm: Option<&mut [[T; N]; N]>,
    cfg: &SignCfg<T>,
) -> Result<Option<u32>, SignFail> {
    let half: T = c(0.5);
    let mut stop = Stop::new(cfg);
    let mut nf2 = norm2(f);
    let mut w = [[T::zero(); N]; N];
    for k in 0..cfg.max_iter {
        let mut e = *f;
        let det = invert(&mut e, piv_tol(nf2, N)).map_err(|()| SignFail::Singular)?;
        let ck = stop.scale(cfg.scaling, det, nf2, || norm2(&e), N);
        let (fx, fy) = (half / ck, half * ck);
        if let Some(cm) = cm.as_deref_mut() {
            matmul(&mut w, cm, &e);
            // Row i of E' W is sum_l E[l][i] W[l][:]. It depends on W and
            // E only, so C is overwritten row by row; E' C E is symmetric,
            // so only its upper triangle is formed.
            for i in 0..N {
                let mut row = [T::zero(); N];
                for (erow, wrow) in e.iter().zip(w.iter()) {
                    let s = erow[i];
                    if s == T::zero() {
                        continue;
                    }
                    for (r, &wv) in row[i..].iter_mut().zip(&wrow[i..]) {
                        *r += s * wv;
                    }
                }
                for (cv, &rv) in cm[i][i..].iter_mut().zip(&row[i..]) {
                    *cv = fx * *cv + fy * rv;
                }
            }
            super::dense::mirror_upper(cm);
        }
        let mut dacc = [T::zero(); N];
        let mut nacc = [T::zero(); N];
        for (frow, erow) in f.iter_mut().zip(e.iter()) {
            for (((fv, &ev), da), na) in frow.iter_mut().zip(erow).zip(&mut dacc).zip(&mut nacc) {
                let xn = fx * *fv + fy * ev;
                let dv = xn - *fv;
                *da += dv * dv;
                *na += xn * xn;
                *fv = xn;
            }
        }
        let diff2 = dacc.iter().fold(T::zero(), |s, &v| s + v);
        nf2 = nacc.iter().fold(T::zero(), |s, &v| s + v);
        if stop.done(diff2, nf2)? {
            let mut dev2 = T::zero();
            for (i, frow) in f.iter().enumerate() {
                for (j, &v) in frow.iter().enumerate() {
                    let t = if i == j { v + T::one() } else { v };
                    dev2 += t * t;
                }
            }
            if !(dev2 < c(0.25)) {
                return Ok(None);
            }
            if let Some(cm) = cm {
                for v in cm.iter_mut().flatten() {
                    *v *= half;
                }
                if !all_finite(cm.as_flattened()) {
                    return Err(SignFail::NonFinite);
                }
            }
            return Ok(Some(k + 1));
        }
    }
    Err(SignFail::NoConvergence)
}

#[cfg(test)]
mod tests {
    use super::super::SignScaling;
    use super::*;

    #[test]
    fn lyapunov_solves_and_detects_unstable_matrices() {
        // F = [[-1, 2], [0, -3]], C = I: check F'X + XF + C = 0.
        let f0 = [[-1.0, 2.0], [0.0, -3.0]];
        let cfg = SignCfg {
            max_iter: 40,
            tol: 1e-8,
            scaling: SignScaling::Determinant,
            square: false,
        };
        let mut f = f0;
        let mut cm = [[1.0, 0.0], [0.0, 1.0]];
        assert!(lyapunov(&mut f, Some(&mut cm), &cfg).unwrap().is_some());
        for i in 0..2 {
            for j in 0..2 {
                let mut r: f64 = if i == j { 1.0 } else { 0.0 };
                for k in 0..2 {
                    r += f0[k][i] * cm[k][j] + cm[i][k] * f0[k][j];
                }
                assert!(r.abs() < 1e-12, "residual {r} at {i},{j}");
            }
        }
        // One eigenvalue in the right half-plane.
        let mut f = [[1.0, 2.0], [0.0, -3.0]];
        assert_eq!(lyapunov(&mut f, None, &cfg), Ok(None));
    }
}
