//! The mixer: the effectiveness matrix from signed squared rotor speeds to
//! the wrench about the centre of mass, computed from the rotor geometry.

use crate::error::ModelError;
use crate::rotor::Rotor;
use crate::scalar::{all_finite, c, signed_square, to_f64, Real};
use crate::state::Wrench;
use nalgebra::{Matrix4, Vector3, Vector4};

/// `wrench = E u` with `u_i = sign(w_i) w_i^2`.
///
/// Column `i` of `E` is `[k_i, k_i (y_i - y_c), -k_i (x_i - x_c), -s_i k_m,i]`:
/// thrust along body z, the moment `(r_i - c) x (0, 0, F_i)` of that thrust
/// about the centre of mass `c`, and the rotor's drag reaction torque with its
/// spin sign `s_i` (Beniak eq. 9, generalised to any geometry; Belkheiri
/// eq. 25 and the thesis's eq. 25-27 are the "+" special case). A vertical
/// offset of the rotor plane does not enter: thrust is parallel to body z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer<T> {
    effectiveness: Matrix4<T>,
    inverse: Matrix4<T>,
}

impl<T: Real> Mixer<T> {
    /// Builds the mixer for rotors about the centre of mass `com` (offset from
    /// the geometric centre, body frame). Fails when the geometry cannot set
    /// thrust and all three torques independently, also when it can only in
    /// exact arithmetic (a row, e.g. of torque coefficients, so small that
    /// the inverse overflows).
    pub fn new(rotors: &[Rotor<T>; 4], com: &Vector3<T>) -> Result<Self, ModelError> {
        let e = effectiveness(rotors, com);
        // Rows carry different units (N and N m) and magnitudes: equilibrate
        // them before judging conditioning so the test is scale-free.
        let mut scaled = e;
        let mut row_scale = Vector4::zeros();
        for row in 0..4 {
            let m = (0..4).fold(T::zero(), |a, j| a.max(scaled[(row, j)].abs()));
            if m == T::zero() {
                return Err(ModelError::SingularMixer { rcond: 0.0 });
            }
            row_scale[row] = m;
            for j in 0..4 {
                scaled[(row, j)] /= m;
            }
        }
        let inv_scaled = scaled
            .try_inverse()
            .ok_or(ModelError::SingularMixer { rcond: 0.0 })?;
        let rcond = T::one() / (norm1(&scaled) * norm1(&inv_scaled));
        if !(rcond > c::<T>(1e3) * T::default_epsilon()) {
            return Err(ModelError::SingularMixer {
                rcond: to_f64(rcond),
            });
        }
        // The direct inverse overflows (or its determinant underflows) when
        // a row is tiny, e.g. a torque coefficient of 1e-300, although the
        // equilibrated matrix is well conditioned: then use
        // E^-1 = S^-1 D^-1 (E = D S, D the row scales). A row so small that
        // even that overflows is zero in the working precision, and is
        // refused like an exactly zero row.
        let inverse = match e.try_inverse() {
            Some(inv) if all_finite(&inv) => inv,
            _ => {
                let mut inv = inv_scaled;
                for j in 0..4 {
                    for i in 0..4 {
                        inv[(i, j)] /= row_scale[j];
                    }
                }
                if !all_finite(&inv) {
                    return Err(ModelError::SingularMixer { rcond: 0.0 });
                }
                inv
            }
        };
        Ok(Self {
            effectiveness: e,
            inverse,
        })
    }

    /// The effectiveness matrix `E`.
    #[inline]
    pub fn effectiveness(&self) -> &Matrix4<T> {
        &self.effectiveness
    }

    /// `E^-1`.
    #[inline]
    pub fn inverse(&self) -> &Matrix4<T> {
        &self.inverse
    }

    /// The wrench produced by rotor speeds `w` (rad/s).
    #[inline]
    pub fn wrench(&self, w: &Vector4<T>) -> Wrench<T> {
        Wrench::from_vector(&(self.effectiveness * w.map(signed_square)))
    }

    /// The signed squared speeds `E^-1 wrench` that produce `wrench` exactly;
    /// entries may be negative or beyond the limits (see quad-control's
    /// allocator for a limited inverse).
    #[inline]
    pub fn squared_speeds(&self, wrench: &Wrench<T>) -> Vector4<T> {
        self.inverse * wrench.to_vector()
    }
}

fn effectiveness<T: Real>(rotors: &[Rotor<T>; 4], com: &Vector3<T>) -> Matrix4<T> {
    let mut e = Matrix4::zeros();
    for (i, r) in rotors.iter().enumerate() {
        let d = r.position - com;
        e[(0, i)] = r.k_thrust;
        e[(1, i)] = r.k_thrust * d[1];
        e[(2, i)] = -r.k_thrust * d[0];
        e[(3, i)] = -r.spin.sign::<T>() * r.k_torque;
    }
    e
}

fn norm1<T: Real>(m: &Matrix4<T>) -> T {
    (0..4).fold(T::zero(), |a, j| {
        a.max((0..4).fold(T::zero(), |s, i| s + m[(i, j)].abs()))
    })
}
