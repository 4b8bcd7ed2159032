//! Why a CARE could not be solved.

use core::fmt;

/// One of the four input matrices of the Riccati equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Operand {
    /// The state matrix `A` (n x n).
    A,
    /// The input matrix `B` (n x m).
    B,
    /// The state weight `Q` (n x n).
    Q,
    /// The input weight `R` (m x m).
    R,
}

impl fmt::Display for Operand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Operand::A => "A",
            Operand::B => "B",
            Operand::Q => "Q",
            Operand::R => "R",
        })
    }
}

/// Why [`solve`](super::solve) returned no solution.
///
/// Every variant means that no stabilizing `P` was returned: the solver never
/// hands back a matrix it could not verify.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum CareError {
    /// An entry of the named input matrix is NaN or infinite.
    NonFiniteInput(Operand),
    /// A tolerance of [`CareOptions`](super::CareOptions) is negative, NaN
    /// or infinite (the field is named).
    InvalidOption(&'static str),
    /// `Q` or `R` differs from its transpose by more than
    /// [`CareOptions::symmetry_tol`](super::CareOptions::symmetry_tol) (relative to its largest entry).
    NotSymmetric(Operand),
    /// `R` is not (numerically) positive definite, so `R^-1` does not exist
    /// or is meaningless in the working precision: after equilibration by
    /// powers of two its condition number may exceed `1 / (16 m eps)`
    /// (`m` inputs; `1.4e14` for two inputs in `f64`, `2.6e5` in `f32`),
    /// where `R` is singular to working precision (module documentation,
    /// "Supported problems and accuracy").
    RNotPositiveDefinite,
    /// `Q` has a negative eigenvalue beyond rounding level: refused by
    /// [`solve_lqr`](super::solve_lqr) and the LQR designs, whose cost
    /// needs `Q >= 0`; [`solve`](super::solve) takes any symmetric `Q`.
    QNotPositiveSemidefinite,
    /// The Hamiltonian matrix has an eigenvalue on (or numerically on) the
    /// imaginary axis: some mode on the imaginary axis is uncontrollable or
    /// unobservable through `Q`, and no stabilizing solution exists.
    ImaginaryAxisEigenvalue,
    /// The stable invariant subspace of the Hamiltonian is not the graph of a
    /// matrix, or the closed loop `A - B K` is not Hurwitz: `(A, B)` is not
    /// stabilizable.
    NotStabilizable,
    /// An iteration did not meet its stopping test within its cap. For the
    /// Hamiltonian's sign this can also mean eigenvalues exactly on the
    /// imaginary axis that are no uncontrollable or unobservable mode (an
    /// indefinite `Q` can put them there): Newton's map keeps them on the
    /// axis, where the iterates wander instead of turning singular.
    NoConvergence {
        /// Which iteration ran out.
        stage: Stage,
        /// The cap that was reached.
        iterations: u32,
    },
    /// The best `P` found leaves a relative residual above
    /// [`CareOptions::max_residual`](super::CareOptions::max_residual), or a
    /// residual above `max(max_residual, 1e-4)` relative to the terms
    /// `Q`, `A'P + PA` and `PGP` actually summed: the problem is too
    /// ill-conditioned for the working precision, or the options stopped
    /// the iterations too early.
    Inaccurate,
    /// A non-finite number appeared inside the computation (the data are
    /// scaled beyond the range of the floating-point type).
    NumericalOverflow,
    /// A block of the coupling graph (step 2 of the
    /// [module documentation](super)) has more states than the block solver
    /// takes ([`MAX_BLOCK_STATES`](super::MAX_BLOCK_STATES)); the number of
    /// states of that block is given.
    BlockTooLarge(usize),
    /// A block of the coupling graph has a number of states (given) whose
    /// kernel this build does not contain: the crate was built with the
    /// `care-blocks-only` feature and without `care-block-N` for that
    /// order (module documentation, "Choosing the block sizes").
    BlockSizeNotCompiled(usize),
}

/// The iterative stage of the solver that an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// The Newton iteration for the sign of the Hamiltonian.
    HamiltonianSign,
    /// The sign iteration that solves the closed-loop Lyapunov equation of a
    /// Newton-Kleinman refinement step.
    Lyapunov,
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Stage::HamiltonianSign => "the Newton iteration for the sign of the Hamiltonian",
            Stage::Lyapunov => "the sign iteration for the closed-loop Lyapunov equation",
        })
    }
}

impl CareError {
    /// A stable, machine-readable name of the variant (`"not_stabilizable"`,
    /// ...), for bindings and logs that must not parse messages.
    pub fn kind(&self) -> &'static str {
        match self {
            CareError::NonFiniteInput(_) => "non_finite_input",
            CareError::InvalidOption(_) => "invalid_option",
            CareError::NotSymmetric(_) => "not_symmetric",
            CareError::RNotPositiveDefinite => "r_not_positive_definite",
            CareError::QNotPositiveSemidefinite => "q_not_positive_semidefinite",
            CareError::ImaginaryAxisEigenvalue => "imaginary_axis_eigenvalue",
            CareError::NotStabilizable => "not_stabilizable",
            CareError::NoConvergence { .. } => "no_convergence",
            CareError::Inaccurate => "inaccurate",
            CareError::NumericalOverflow => "numerical_overflow",
            CareError::BlockTooLarge(_) => "block_too_large",
            CareError::BlockSizeNotCompiled(_) => "block_size_not_compiled",
        }
    }
}

impl fmt::Display for CareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CareError::NonFiniteInput(op) => {
                write!(f, "input matrix {op} contains a NaN or infinite entry")
            }
            CareError::InvalidOption(what) => {
                write!(f, "option {what} must be non-negative and finite")
            }
            CareError::NotSymmetric(op) => write!(f, "weight matrix {op} is not symmetric"),
            CareError::RNotPositiveDefinite => {
                f.write_str("input weight R is not symmetric positive definite")
            }
            CareError::QNotPositiveSemidefinite => {
                f.write_str("state weight Q is not symmetric positive semidefinite")
            }
            CareError::ImaginaryAxisEigenvalue => f.write_str(
                "the Hamiltonian has an eigenvalue on the imaginary axis \
                 (a mode on the imaginary axis is uncontrollable or unobservable); \
                 no stabilizing solution exists",
            ),
            CareError::NotStabilizable => f.write_str(
                "(A, B) is not stabilizable: the stable invariant subspace of the \
                 Hamiltonian is not a graph and no stabilizing solution exists",
            ),
            CareError::NoConvergence { stage, iterations } => {
                write!(f, "{stage} did not converge within {iterations} iterations")
            }
            CareError::Inaccurate => f.write_str(
                "the best solution found has a relative residual above the accepted \
                 maximum: the problem is too ill-conditioned for this precision",
            ),
            CareError::NumericalOverflow => f.write_str(
                "a non-finite number appeared during the computation \
                 (the data exceed the range of the floating-point type)",
            ),
            CareError::BlockTooLarge(n) => write!(
                f,
                "a coupled block of {n} states exceeds the {} the block solver takes",
                super::MAX_BLOCK_STATES
            ),
            CareError::BlockSizeNotCompiled(n) => write!(
                f,
                "a coupled block of {n} states needs the block kernel of order {n}, \
                 which this build leaves out (enable the quad-control feature \
                 care-block-{n} or care-blocks-all)"
            ),
        }
    }
}

impl core::error::Error for CareError {}
