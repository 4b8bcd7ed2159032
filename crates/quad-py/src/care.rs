//! The CARE solver for every size it supports.
//!
//! `quad_control::care::solve` is generic over const sizes `N <= 12`,
//! `M <= 4`; Python hands over runtime shapes, so [`solver_for`] picks one of
//! the 48 monomorphized instances from a table written by a macro. Each
//! instance is a thin typed shell over the solver's runtime-size kernel.

use crate::convert::{as_f64_array, copy_rows, guarded, rows_out, value_error};
use crate::errors;
use nalgebra::SMatrix;
use numpy::{PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use quad_control::care::{self as rcare, CareError as RustCareError, CareOptions, SignScaling};

/// The most states of the instance table below (`solver_for`).
const N_MAX: usize = 12;
/// The most inputs the solver takes.
const M_MAX: usize = rcare::MAX_INPUTS;

/// The solution in row-major form, in fixed buffers (a solve called in a
/// loop allocates nothing on the Rust side but its result's arrays).
pub struct Solved {
    /// `P` in its first `n * n` entries.
    pub p: [f64; N_MAX * N_MAX],
    /// `K` in its first `m * n` entries.
    pub k: [f64; M_MAX * N_MAX],
    pub sign_iterations: u32,
    pub refinement_steps: u32,
    pub blocks: usize,
    pub residual: f64,
}

type SolveFn =
    fn(&[f64], &[f64], &[f64], &[f64], &CareOptions<f64>) -> Result<Solved, RustCareError>;

/// Writes `m` row by row into the front of `out`.
fn row_major<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>, out: &mut [f64]) {
    // The rows of `m` are the columns of its transpose, which nalgebra
    // stores contiguously.
    for (o, v) in out.iter_mut().zip(m.transpose().as_slice()) {
        *o = *v;
    }
}

fn solve_sized<const N: usize, const M: usize>(
    a: &[f64],
    b: &[f64],
    q: &[f64],
    r: &[f64],
    opts: &CareOptions<f64>,
) -> Result<Solved, RustCareError> {
    let a = SMatrix::<f64, N, N>::from_row_slice(a);
    let b = SMatrix::<f64, N, M>::from_row_slice(b);
    let q = SMatrix::<f64, N, N>::from_row_slice(q);
    let r = SMatrix::<f64, M, M>::from_row_slice(r);
    let s = rcare::solve(&a, &b, &q, &r, opts)?;
    let mut p = [0.0; N_MAX * N_MAX];
    let mut k = [0.0; M_MAX * N_MAX];
    row_major(&s.p, &mut p);
    row_major(&s.k, &mut k);
    Ok(Solved {
        p,
        k,
        sign_iterations: s.sign_iterations,
        refinement_steps: s.refinement_steps,
        blocks: s.blocks,
        residual: s.residual,
    })
}

macro_rules! care_table {
    ($($n:literal)*) => {
        /// The solver instance for `n` states and `m` inputs.
        fn solver_for(n: usize, m: usize) -> Option<SolveFn> {
            match (n, m) {
                $(
                    ($n, 1) => Some(solve_sized::<$n, 1>),
                    ($n, 2) => Some(solve_sized::<$n, 2>),
                    ($n, 3) => Some(solve_sized::<$n, 3>),
                    ($n, 4) => Some(solve_sized::<$n, 4>),
                )*
                _ => None,
            }
        }
    };
}

care_table!(1 2 3 4 5 6 7 8 9 10 11 12);

/// Solves the CARE for runtime-shaped row-major data (sizes checked by the
/// caller).
pub fn solve_dyn(
    n: usize,
    m: usize,
    a: &[f64],
    b: &[f64],
    q: &[f64],
    r: &[f64],
    opts: &CareOptions<f64>,
) -> PyResult<Solved> {
    let f = solver_for(n, m).ok_or_else(|| {
        value_error(format!(
            "care supports 1..=12 states and 1..=4 inputs, got n = {n}, m = {m}"
        ))
    })?;
    f(a, b, q, r, opts).map_err(errors::care)
}

fn shape_text(s: &[usize]) -> String {
    format!("{s:?}").replace('[', "(").replace(']', ")")
}

/// The result of :func:`care` with ``full_output=True``.
///
/// Attributes: ``P`` (n, n) the stabilizing solution, ``K`` (m, n) the
/// gain ``R^-1 B' P``, ``sign_iterations``, ``refinement_steps``,
/// ``blocks`` (independent sub-problems solved), ``residual`` (relative
/// residual ``||A'P + PA - PGP + Q||_F / (||Q||_F + 2||A||_F||P||_F +
/// ||G||_F||P||_F^2)``).
#[pyclass(module = "quadctl", frozen)]
pub struct CareResult {
    n: usize,
    m: usize,
    s: Solved,
}

#[pymethods]
impl CareResult {
    /// The stabilizing solution P (n, n).
    #[getter(P)]
    fn p<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_out(py, self.n, self.n, &self.s.p[..self.n * self.n])
    }
    /// The optimal gain K = R^-1 B' P (m, n); ``u = -K x``.
    #[getter(K)]
    fn k<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_out(py, self.m, self.n, &self.s.k[..self.m * self.n])
    }
    /// Newton steps of the Hamiltonian sign iteration (largest over blocks).
    #[getter]
    fn sign_iterations(&self) -> u32 {
        self.s.sign_iterations
    }
    /// Alias of ``sign_iterations``.
    #[getter]
    fn iterations(&self) -> u32 {
        self.s.sign_iterations
    }
    /// Newton-Kleinman refinement steps kept.
    #[getter]
    fn refinement_steps(&self) -> u32 {
        self.s.refinement_steps
    }
    /// Number of independent blocks the problem split into.
    #[getter]
    fn blocks(&self) -> usize {
        self.s.blocks
    }
    /// Relative residual of the Riccati equation at P.
    #[getter]
    fn residual(&self) -> f64 {
        self.s.residual
    }
    fn __repr__(&self) -> String {
        format!(
            "CareResult(n={}, m={}, sign_iterations={}, refinement_steps={}, blocks={}, residual={:e})",
            self.n,
            self.m,
            self.s.sign_iterations,
            self.s.refinement_steps,
            self.s.blocks,
            self.s.residual
        )
    }
}

fn scaling(s: &str) -> PyResult<SignScaling> {
    match s {
        "determinant" => Ok(SignScaling::Determinant),
        "frobenius" => Ok(SignScaling::Frobenius),
        "none" => Ok(SignScaling::None),
        _ => Err(value_error(format!(
            "scaling must be \"determinant\", \"frobenius\" or \"none\", got {s:?}"
        ))),
    }
}

/// The stabilizing solution of ``A'P + PA - P B R^-1 B' P + Q = 0``.
///
/// ``A`` (n, n), ``B`` (n, m) (a 1-D ``B`` of length n is one column),
/// ``Q`` (n, n) symmetric (indefinite is allowed: the equation needs only
/// a stabilizing solution, which it says when there is none), ``R``
/// (m, m) symmetric positive definite (a scalar when m = 1), for 1 <= n <= 12 and
/// 1 <= m <= 4. Returns ``P`` (n, n), or with ``full_output=True`` a
/// :class:`CareResult` with ``P``, ``K``, the iteration counts and the
/// relative residual.
///
/// Method: Hamiltonian sign iteration with exact decoupling, balancing and
/// Newton-Kleinman refinement (see the Rust docs of ``quad_control::care``).
/// Keyword options override the solver's defaults: ``max_sign_iterations``
/// (40), ``sign_tol`` (sqrt(eps)), ``scaling`` (``"determinant"``,
/// ``"frobenius"``, ``"none"``), ``balance`` (True), ``decouple`` (True),
/// ``max_refinement_steps`` (4), ``max_lyapunov_iterations`` (40),
/// ``residual_target`` (16 eps), ``max_residual`` (sqrt(eps)),
/// ``symmetry_tol`` (100 eps).
///
/// Raises :class:`CareError` (a ``ValueError``) when no stabilizing
/// solution exists or cannot be computed (``e.kind`` says why), and
/// ``ValueError``/``TypeError`` for wrong shapes or dtypes.
///
/// >>> import numpy as np, quadctl
/// >>> A = np.array([[0.0, 1.0], [0.0, 0.0]]); B = np.array([[0.0], [1.0]])
/// >>> r = quadctl.care(A, B, np.diag([100.0, 100.0]), np.eye(1), full_output=True)
/// >>> np.round(r.K, 2).tolist()   # Belkheiri Table II: (10, 10.95)
/// [[10.0, 10.95]]
#[pyfunction]
#[pyo3(signature = (
    A, B, Q, R, *, full_output = false, max_sign_iterations = None, sign_tol = None,
    scaling = None, balance = None, decouple = None, max_refinement_steps = None,
    max_lyapunov_iterations = None, residual_target = None, max_residual = None,
    symmetry_tol = None
))]
#[allow(non_snake_case, clippy::too_many_arguments)]
pub fn care<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    full_output: bool,
    max_sign_iterations: Option<u32>,
    sign_tol: Option<f64>,
    scaling: Option<&str>,
    balance: Option<bool>,
    decouple: Option<bool>,
    max_refinement_steps: Option<u32>,
    max_lyapunov_iterations: Option<u32>,
    residual_target: Option<f64>,
    max_residual: Option<f64>,
    symmetry_tol: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        let mut opts = CareOptions::<f64>::default();
        if let Some(v) = max_sign_iterations {
            opts.max_sign_iterations = v;
        }
        if let Some(v) = sign_tol {
            opts.sign_tol = v;
        }
        if let Some(v) = scaling {
            opts.scaling = self::scaling(v)?;
        }
        if let Some(v) = balance {
            opts.balance = v;
        }
        if let Some(v) = decouple {
            opts.decouple = v;
        }
        if let Some(v) = max_refinement_steps {
            opts.max_refinement_steps = v;
        }
        if let Some(v) = max_lyapunov_iterations {
            opts.max_lyapunov_iterations = v;
        }
        if let Some(v) = residual_target {
            opts.residual_target = v;
        }
        if let Some(v) = max_residual {
            opts.max_residual = v;
        }
        if let Some(v) = symmetry_tol {
            opts.symmetry_tol = v;
        }
        for (name, v) in [
            ("sign_tol", opts.sign_tol),
            ("residual_target", opts.residual_target),
            ("max_residual", opts.max_residual),
            ("symmetry_tol", opts.symmetry_tol),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(value_error(format!(
                    "{name} must be non-negative and finite, got {v}"
                )));
            }
        }

        // The operands are copied into stack buffers sized for the largest
        // problem, so that a call allocates nothing before the solve.
        let a_arr = as_f64_array(A, "A")?;
        let sa = a_arr.shape();
        let n = match sa {
            [r, c] if r == c && (1..=N_MAX).contains(r) => *r,
            [r, c] if r == c => {
                return Err(value_error(format!(
                    "A must have 1 to 12 rows (the solver's capacity), got shape {}",
                    shape_text(sa)
                )))
            }
            _ => {
                return Err(value_error(format!(
                    "A must be a square matrix (n, n), got shape {}",
                    shape_text(sa)
                )))
            }
        };
        let b_arr = as_f64_array(B, "B")?;
        let sb = b_arr.shape();
        let m = match sb {
            [r] if *r == n => 1,
            [r, c] if *r == n && (1..=M_MAX).contains(c) => *c,
            [r, _] if *r == n => {
                return Err(value_error(format!(
                    "B must have 1 to 4 columns (inputs), got shape {}",
                    shape_text(sb)
                )))
            }
            _ => {
                return Err(value_error(format!(
                    "B must have shape (n, m) with n = {n} rows like A, got shape {}",
                    shape_text(sb)
                )))
            }
        };
        let q_arr = as_f64_array(Q, "Q")?;
        let sq = q_arr.shape();
        if sq != [n, n] {
            return Err(value_error(format!(
                "Q must have shape ({n}, {n}) like A, got shape {}",
                shape_text(sq)
            )));
        }
        let r_arr = as_f64_array(R, "R")?;
        let sr = r_arr.shape();
        let r_ok = sr == [m, m] || (m == 1 && (sr.is_empty() || sr == [1]));
        if !r_ok {
            return Err(value_error(format!(
                "R must have shape ({m}, {m}) for the {m} columns of B, got shape {}",
                shape_text(sr)
            )));
        }
        let mut a = [0.0; N_MAX * N_MAX];
        let mut b = [0.0; N_MAX * M_MAX];
        let mut q = [0.0; N_MAX * N_MAX];
        let mut r = [0.0; M_MAX * M_MAX];
        let (a, b, q, r) = (
            &mut a[..n * n],
            &mut b[..n * m],
            &mut q[..n * n],
            &mut r[..m * m],
        );
        copy_rows(&a_arr, "A", a)?;
        copy_rows(&b_arr, "B", b)?;
        copy_rows(&q_arr, "Q", q)?;
        copy_rows(&r_arr, "R", r)?;
        let s = py.detach(|| solve_dyn(n, m, a, b, q, r, &opts))?;
        if full_output {
            Ok(Bound::new(py, CareResult { n, m, s })?.into_any())
        } else {
            Ok(rows_out(py, n, n, &s.p[..n * n]).into_any())
        }
    })
}

/// The LQR gain of ``x' = A x + B u`` for ``J = int x'Qx + u'Ru dt``:
/// returns ``(K, P)`` with ``u = -K x`` (same conventions and errors as
/// :func:`care`; python-control's ``lqr`` returns the same ``K`` and ``P``).
///
/// >>> import numpy as np, quadctl
/// >>> K, P = quadctl.lqr(np.zeros((1, 1)), np.ones((1, 1)), np.eye(1), np.eye(1))
/// >>> round(float(K[0, 0]), 12), round(float(P[0, 0]), 12)
/// (1.0, 1.0)
#[pyfunction]
#[allow(non_snake_case)]
pub fn lqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let res = care(
        py, A, B, Q, R, true, None, None, None, None, None, None, None, None, None, None,
    )?;
    Ok((res.getattr("K")?, res.getattr("P")?))
}
