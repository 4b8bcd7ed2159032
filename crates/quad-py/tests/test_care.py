"""quadctl.care against scipy.linalg.solve_continuous_are and SLICOT (slycot
sb02od, sb02md) on the quadrotor problems and on random stabilizable
systems of every size."""

from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg
import slycot
from hypothesis import assume, given, note
from hypothesis import strategies as st

import quadctl
from care_problems import random_care_problem
from conftest import BELKHEIRI_Q, BELKHEIRI_R, THESIS_Q, THESIS_R

RTOL = 1e-8  # agreement required of P, relative to its largest entry


def rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def slicot_od(a, b, q, r):
    n, m = b.shape
    return slycot.sb02od(n, m, a, b, q, r, "C")[0]


def slicot_md(a, b, q, r):
    g = b @ np.linalg.solve(r, b.T)
    return slycot.sb02md(a.shape[0], a, g, q, "C")[0]


def hover(name):
    return quadctl.hover_linearization(getattr(quadctl.Params, name)())[:2]


QUAD_PROBLEMS = {
    "belkheiri-thesis-weights": ("belkheiri2012", THESIS_Q, THESIS_R),
    "belkheiri-belkheiri-weights": ("belkheiri2012", BELKHEIRI_Q, BELKHEIRI_R),
    "asymmetric-thesis-weights": ("beniak2016_hoverable", THESIS_Q, THESIS_R),
    "asymmetric-belkheiri-weights": ("beniak2016_hoverable", BELKHEIRI_Q, BELKHEIRI_R),
    "belkheiri-drag-thesis-weights": ("belkheiri2012_with_drag", THESIS_Q, THESIS_R),
}


@pytest.mark.parametrize("problem", sorted(QUAD_PROBLEMS))
def test_quadrotor_problems_agree_with_scipy_and_slicot(problem):
    name, q, r = QUAD_PROBLEMS[problem]
    a, b = hover(name)
    res = quadctl.care(a, b, q, r, full_output=True)
    p = res.P
    for ref, solver in ((scipy.linalg.solve_continuous_are(a, b, q, r), "scipy"), (slicot_od(a, b, q, r), "sb02od"), (slicot_md(a, b, q, r), "sb02md")):
        err = rel(p, ref)
        print(f"{problem}: |P - P_{solver}| / |P| = {err:.1e}")
        assert err < RTOL, (solver, err)
    np.testing.assert_allclose(res.K, np.linalg.solve(r, b.T @ p), rtol=1e-10, atol=1e-12 * np.abs(res.K).max())
    assert np.all(np.linalg.eigvals(a - b @ res.K).real < 0)
    assert res.residual < 1e-12
    np.testing.assert_array_equal(p, p.T)


def test_result_fields_and_plain_call_agree():
    a, b = hover("belkheiri2012")
    res = quadctl.care(a, b, THESIS_Q, THESIS_R, full_output=True)
    np.testing.assert_array_equal(quadctl.care(a, b, THESIS_Q, THESIS_R), res.P)
    assert res.P.shape == (12, 12) and res.K.shape == (4, 12)
    assert res.blocks == 4  # x-theta, y-phi, z, psi decouple exactly
    assert 1 <= res.sign_iterations == res.iterations <= 40
    assert res.refinement_steps >= 0
    k, p = quadctl.lqr(a, b, THESIS_Q, THESIS_R)
    np.testing.assert_array_equal(k, res.K)
    np.testing.assert_array_equal(p, res.P)
    for opts in (dict(scaling="frobenius"), dict(scaling="none"), dict(decouple=False), dict(balance=False), dict(max_refinement_steps=0)):
        assert rel(quadctl.care(a, b, THESIS_Q, THESIS_R, **opts), res.P) < RTOL, opts


def random_problem(n, m, seed, scale, q_rank, r_cond):
    """A random (A, B) (controllable with probability one), Q = C'C of rank
    q_rank (observable with probability one), R = D'D with condition
    number about r_cond."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n)) * scale / np.sqrt(n)
    b = rng.normal(size=(n, m))
    c = rng.normal(size=(q_rank, n))
    q = c.T @ c
    u, _ = np.linalg.qr(rng.normal(size=(m, m)))
    r = u @ np.diag(np.geomspace(1.0, r_cond, m)) @ u.T
    r = 0.5 * (r + r.T)
    return a, b, q, r


def well_posed(a, b, q, r):
    """scipy's answer if the problem is conditioned well enough for a 1e-8
    comparison to mean something, else None.

    Random systems are occasionally so ill-conditioned (cond(P) of 1e8 to
    1e12) that no f64 solver gets 8 digits: on those, scipy and SLICOT
    disagree with each other by 1e-9 to 1e-5 and all three solvers are off
    by that much from a 60-digit Newton-Kleinman reference (quadctl by up to
    a few times more than the other two). A problem counts as well posed
    when the two references agree to 1e-10 and the closed loop has a
    stability margin.
    """
    try:
        p = scipy.linalg.solve_continuous_are(a, b, q, r)
        p_slicot = slicot_od(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError, slycot.exceptions.SlycotArithmeticError):
        return None
    if not (np.all(np.isfinite(p)) and rel(p_slicot, p) < 1e-10):
        return None
    k = np.linalg.solve(r, b.T @ p)
    ev = np.linalg.eigvals(a - b @ k)
    margin = -ev.real.max() / max(1.0, np.abs(ev).max())
    if margin < 1e-3:
        return None
    return p


@pytest.mark.parametrize("n", range(1, 13))
@pytest.mark.parametrize("m", range(1, 5))
def test_every_size_agrees_with_scipy_and_slicot(n, m):
    """A fixed random problem for each of the 48 (n, m) instances (the
    first well-posed one from a fixed seed)."""
    for seed in range(100 * n + m, 100 * n + m + 20):
        a, b, q, r = random_problem(n, m, seed=seed, scale=1.0, q_rank=n, r_cond=10.0)
        p_ref = well_posed(a, b, q, r)
        if p_ref is not None:
            break
    assert p_ref is not None
    p = quadctl.care(a, b, q, r)
    assert rel(p, p_ref) < RTOL
    assert rel(p, slicot_od(a, b, q, r)) < RTOL


@given(
    n=st.integers(1, 12),
    m=st.integers(1, 4),
    seed=st.integers(0, 2**32 - 1),
    scale=st.floats(0.05, 4.0),
    q_rank_frac=st.floats(0.0, 1.0),
    r_cond=st.floats(1.0, 1e3),
)
def test_random_stabilizable_systems_agree(n, m, seed, scale, q_rank_frac, r_cond):
    q_rank = max(1, int(round(q_rank_frac * n)))
    a, b, q, r = random_problem(n, m, seed, scale, q_rank, r_cond)
    p_ref = well_posed(a, b, q, r)
    assume(p_ref is not None)
    res = quadctl.care(a, b, q, r, full_output=True)
    e_scipy = rel(res.P, p_ref)
    e_slicot = rel(res.P, slicot_od(a, b, q, r))
    note(f"n={n} m={m} q_rank={q_rank} scipy {e_scipy:.1e} slicot {e_slicot:.1e} residual {res.residual:.1e}")
    assert e_scipy < RTOL
    assert e_slicot < RTOL
    assert np.all(np.linalg.eigvals(a - b @ res.K).real < 0)


# --- the cases with no stabilizing solution ------------------------------------
#
# What each solver does (scipy 1.17, slycot 0.7):
#
# | case                                   | quadctl                   | scipy                          | sb02od                 | sb02md                 |
# |----------------------------------------|---------------------------|--------------------------------|------------------------|------------------------|
# | unstable mode not controllable         | CareError not_stabilizable| LinAlgError                    | SlycotArithmeticError  | SlycotArithmeticError  |
# | marginal mode (0) unobservable via Q   | CareError imaginary_axis  | returns P, A - BK not Hurwitz  | returns X, not Hurwitz | SlycotArithmeticError  |
# | oscillator, no input, no weight        | CareError imaginary_axis  | returns P = 0, eig +-j         | SlycotArithmeticError  | SlycotArithmeticError  |
#
# quadctl never returns a P it could not certify as stabilizing.

UNSOLVABLE = {
    "uncontrollable-unstable": (np.diag([1.0, -1.0]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1), {"not_stabilizable"}),
    # Found by the Rust fuzzer: the mode at +2 of A (eigenvector (1, 1)) is
    # uncontrollable and Q is badly scaled; a P huge along (1, 1) once passed
    # the norm-bound residual test.
    "uncontrollable-badly-scaled-q": (
        np.array([[1.0, 1.0], [1.0, 1.0]]),
        np.array([[1.0], [-1.0]]),
        np.array([[0.0625, 15.0625], [15.0625, 3631.0625]]),
        np.array([[0.01]]),
        {"not_stabilizable"},
    ),
    "marginal-unobservable": (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.diag([0.0, 1.0]), np.eye(1), {"imaginary_axis_eigenvalue"}),
    # An undamped oscillator that neither input nor weight reaches, beside a
    # controlled stable mode: its decoupled block has Q = G = 0.
    "oscillator-unreached": (
        np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
        np.array([[0.0], [0.0], [1.0]]),
        np.diag([0.0, 0.0, 1.0]),
        np.eye(1),
        {"imaginary_axis_eigenvalue"},
    ),
}


def hurwitz(a, b, r, p):
    k = np.linalg.solve(r, b.T @ p)
    return bool(np.all(np.linalg.eigvals(a - b @ k).real < -1e-9))


@pytest.mark.parametrize("case", sorted(UNSOLVABLE))
def test_unsolvable_cases_are_reported(case):
    a, b, q, r, kinds = UNSOLVABLE[case]
    with pytest.raises(quadctl.CareError) as info:
        quadctl.care(a, b, q, r)
    assert info.value.kind in kinds
    assert isinstance(info.value, ValueError)
    assert "no stabilizing solution" in str(info.value)
    # scipy either raises or returns a P whose closed loop is not Hurwitz.
    try:
        p = scipy.linalg.solve_continuous_are(a, b, q, r)
    except np.linalg.LinAlgError:
        pass
    else:
        assert not hurwitz(a, b, r, p)
    # SLICOT likewise.
    for solve in (slicot_od, slicot_md):
        try:
            x = solve(a, b, q, r)
        except slycot.exceptions.SlycotArithmeticError:
            continue
        assert not hurwitz(a, b, r, x)


@pytest.mark.parametrize(
    "args, kind",
    [
        ((np.zeros((2, 2)), np.ones((2, 1)), np.eye(2), -np.eye(1)), "r_not_positive_definite"),
        # The equation takes any symmetric Q (issue 21); this pair has an
        # uncontrollable mode at 0 (quad-control's errors.rs,
        # negative_definite_q_with_an_uncontrollable_mode_on_the_axis).
        ((np.zeros((2, 2)), np.ones((2, 1)), -np.eye(2), np.eye(1)), "imaginary_axis_eigenvalue"),
        ((np.zeros((2, 2)), np.ones((2, 1)), np.array([[1.0, 0.5], [0.0, 1.0]]), np.eye(1)), "not_symmetric"),
        ((np.full((2, 2), np.nan), np.ones((2, 1)), np.eye(2), np.eye(1)), "non_finite_input"),
        ((np.zeros((2, 2)), np.ones((2, 1)), np.eye(2), np.eye(1) * np.inf), "non_finite_input"),
    ],
)
def test_bad_weights_raise_care_error(args, kind):
    with pytest.raises(quadctl.CareError) as info:
        quadctl.care(*args)
    assert info.value.kind == kind


@pytest.mark.parametrize(
    "args, exc, message",
    [
        ((np.zeros((2, 3)), np.ones((2, 1)), np.eye(2), np.eye(1)), ValueError, r"A must be a square matrix \(n, n\), got shape \(2, 3\)"),
        ((np.zeros((13, 13)), np.ones((13, 1)), np.eye(13), np.eye(1)), ValueError, "A must have 1 to 12 rows"),
        ((np.zeros((2, 2)), np.ones((3, 1)), np.eye(2), np.eye(1)), ValueError, "B must have shape \\(n, m\\) with n = 2 rows like A"),
        ((np.zeros((2, 2)), np.ones((2, 5)), np.eye(2), np.eye(5)), ValueError, "B must have 1 to 4 columns"),
        ((np.zeros((2, 2)), np.ones((2, 1)), np.eye(3), np.eye(1)), ValueError, r"Q must have shape \(2, 2\) like A"),
        ((np.zeros((2, 2)), np.ones((2, 2)), np.eye(2), np.eye(1)), ValueError, r"R must have shape \(2, 2\)"),
        ((np.zeros((2, 2), dtype=complex), np.ones((2, 1)), np.eye(2), np.eye(1)), TypeError, "A must hold real numbers"),
        (("A", np.ones((2, 1)), np.eye(2), np.eye(1)), TypeError, "A must hold real numbers"),
    ],
)
def test_bad_shapes_and_dtypes(args, exc, message):
    with pytest.raises(exc, match=message):
        quadctl.care(*args)


def test_conveniences_for_single_input():
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    p1 = quadctl.care(a, np.array([0.0, 1.0]), np.eye(2), 1.0)
    p2 = quadctl.care(a, np.array([[0.0], [1.0]]), np.eye(2), np.eye(1))
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_allclose(p2, scipy.linalg.solve_continuous_are(a, np.array([[0.0], [1.0]]), np.eye(2), np.eye(1)), rtol=1e-12)
    with pytest.raises(ValueError, match="scaling"):
        quadctl.care(a, np.array([0.0, 1.0]), np.eye(2), 1.0, scaling="magic")
    with pytest.raises(quadctl.CareError) as info:
        quadctl.care(a, np.array([0.0, 1.0]), np.eye(2), 1.0, max_sign_iterations=1)
    assert info.value.kind == "no_convergence"



def layouts(x):
    """`x`'s values in every memory layout an argument can arrive in: C and
    Fortran order, a strided view, a view with negative strides, read-only,
    and as nested lists."""
    strided = np.zeros((x.shape[0], 2 * x.shape[1]))
    strided[:, ::2] = x
    reversed_rows = np.flipud(np.flipud(x).copy())
    readonly = x.copy()
    readonly.setflags(write=False)
    return {
        "C": np.ascontiguousarray(x),
        "F": np.asfortranarray(x),
        "strided": strided[:, ::2],
        "negative strides": reversed_rows,
        "read-only": readonly,
        "lists": x.tolist(),
    }


def test_every_argument_layout_gives_the_same_answer():
    """The arguments are read by value, whatever their layout: the same
    bits of P as from C-ordered arrays. A non-symmetric A and B with
    several columns make a layout read in memory order instead of row
    order give another P."""
    a, b, q, r = random_care_problem(6, 3, np.random.default_rng(7))
    want = quadctl.care(a, b, q, r)
    assert not np.array_equal(quadctl.care(a.T.copy(), b, q, r), want)
    for name, x in layouts(a).items():
        np.testing.assert_array_equal(quadctl.care(x, b, q, r), want, err_msg=f"A {name}")
    for name, x in layouts(b).items():
        np.testing.assert_array_equal(quadctl.care(a, x, q, r), want, err_msg=f"B {name}")
    for name, x in layouts(q).items():
        np.testing.assert_array_equal(quadctl.care(a, b, x, r), want, err_msg=f"Q {name}")
    assert np.asfortranarray(a).flags.f_contiguous and not np.asfortranarray(a).flags.c_contiguous
    assert layouts(a)["negative strides"].strides[0] < 0

# --- the classes of issue 21 against scipy -----------------------------------------
#
# Indefinite Q, nearly singular R, stiff dynamics and dense systems without
# block structure, transcribed from the CAREX collection (J. Abels and
# P. Benner, "CAREX - A Collection of Benchmark Examples for Continuous-Time
# Algebraic Riccati Equations (Version 2.0)", SLICOT Working Note 1999-14;
# the same data as quad-control's care/tests/carex.rs), plus the dense
# 12-state, 4-input problem of benches/peers.py.


def carex_1_3():
    """L-1011 aircraft (Beale & Shafai 1989): n = 4, m = 2, Q indefinite."""
    a = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, -1.89, 0.39, -5.53], [0.0, -0.034, -2.98, 2.43], [0.034, -0.0011, -0.99, -0.21]])
    b = np.array([[0.0, 0.0], [0.36, -1.6], [-0.95, -0.032], [0.03, 0.0]])
    q = np.array([[2.313, 2.727, 0.688, 0.023], [2.727, 4.271, 1.148, 0.323], [0.688, 1.148, 0.313, 0.102], [0.023, 0.323, 0.102, 0.083]])
    return a, b, q, np.eye(2), None


def carex_2_2(e):
    """Arnold & Laub 1984, Ex. 3: R = [1 + e, 1; 1, 1], condition number about 4 / e."""
    c = np.array([[10.0, 100.0]])
    return np.diag([-0.1, -0.02]), np.array([[0.1, 0.0], [0.001, 0.01]]), c.T @ c, np.array([[1.0 + e, 1.0], [1.0, 1.0]]), None


def carex_2_5(eps):
    """Laub 1992 (H-infinity): Hamiltonian eigenvalues +-eps +- i, Q indefinite, exact X."""
    a = np.array([[3.0 - eps, 1.0], [4.0, 2.0 - eps]])
    q = np.array([[4 * eps - 11.0, 2 * eps - 5.0], [2 * eps - 5.0, 2 * eps - 2.0]])
    return a, np.ones((2, 1)), q, np.eye(1), np.array([[2.0, 1.0], [1.0, 1.0]])


def carex_2_7(eps):
    """Chow & Kokotovic 1976, magnetic tape: time scales 1 / eps apart."""
    a = np.zeros((4, 4))
    a[0, 1], a[1, 2] = 0.4, 0.345
    a[2, 1], a[2, 2], a[2, 3], a[3, 3] = -0.524 / eps, -0.465 / eps, 0.262 / eps, -1.0 / eps
    b = np.zeros((4, 1))
    b[3, 0] = 1.0 / eps
    return a, b, np.diag([1.0, 0.0, 1.0, 0.0]), np.eye(1), None


def dense_12x4(seed):
    """benches/peers.py's dense problem (seed 0 there)."""
    return (*random_care_problem(12, 4, np.random.default_rng(seed)), None)


ISSUE21 = {
    "indefinite-q-carex-1.3": carex_1_3,
    "indefinite-q-carex-2.5-eps-1": lambda: carex_2_5(1.0),
    "indefinite-q-carex-2.5-eps-1e-3": lambda: carex_2_5(1e-3),
    "ill-conditioned-r-carex-2.2-e-1e-8": lambda: carex_2_2(1e-8),
    "ill-conditioned-r-carex-2.2-e-1e-10": lambda: carex_2_2(1e-10),
    "ill-conditioned-r-carex-2.2-e-1e-12": lambda: carex_2_2(1e-12),
    "stiff-carex-2.7-eps-1e-4": lambda: carex_2_7(1e-4),
    "stiff-carex-2.7-eps-1e-6": lambda: carex_2_7(1e-6),
    "stiff-carex-2.7-eps-1e-8": lambda: carex_2_7(1e-8),
    "dense-12x4-seed-0": lambda: dense_12x4(0),
    "dense-12x4-seed-1": lambda: dense_12x4(1),
}


def exact_g(b, r):
    """G = B R^-1 B' of the stored B and R in exact rational arithmetic,
    rounded once to long double: a working-precision R^-1 is off by
    cond(R) eps (1e-4 at CAREX 2.2's e = 1e-12), far above the residuals
    compared below."""
    m = r.shape[0]
    aug = [[Fraction(float(v)) for v in row] + [Fraction(int(i == j)) for j in range(m)] for i, row in enumerate(r)]
    for k in range(m):
        piv = next(i for i in range(k, m) if aug[i][k] != 0)
        aug[k], aug[piv] = aug[piv], aug[k]
        aug[k] = [v / aug[k][k] for v in aug[k]]
        for i in range(m):
            if i != k and aug[i][k] != 0:
                f = aug[i][k]
                aug[i] = [v - f * w for v, w in zip(aug[i], aug[k])]
    rinv = [row[m:] for row in aug]
    bf = [[Fraction(float(v)) for v in row] for row in b]
    br = [[sum(row[k] * rinv[k][j] for k in range(m)) for j in range(m)] for row in bf]
    return np.array([[float(sum(x[k] * y[k] for k in range(m))) for y in bf] for x in br], dtype=np.longdouble)


def forward_error_bound(a, q, g, p, sep):
    """First-order bound on ||P - P*||_F / ||P||_F for the stabilizing P*
    and the relative residual quadctl reports, both from the residual
    evaluated in long double (x87, 64-bit mantissa) with the exact G.

    The Frechet derivative of P -> A'P + PA - PGP + Q at P* is the
    Lyapunov operator X -> F'X + XF of the closed loop F = A - G P*, so
    P - P* = Omega^-1(Res(P)) + O(||P - P*||^2) and
    ||P - P*||_F <= ||Res(P)||_F / sep(F), sep(F) the smallest singular
    value of I (x) F' + F' (x) I. The residual's own evaluation error,
    at most about 4 n eps_ld (||Q|| + ||A'P + PA|| + ||PGP||), is added."""
    a, q, p = (np.asarray(x, dtype=np.longdouble) for x in (a, q, p))
    lin = a.T @ p + p @ a
    quad = p @ g @ p
    nrm = lambda x: np.sqrt((x * x).sum())  # noqa: E731
    res = nrm(lin - quad + q)
    res += 4 * a.shape[0] * np.finfo(np.longdouble).eps * (nrm(q) + nrm(lin) + nrm(quad))
    rel_res = res / (nrm(q) + 2 * nrm(a) * nrm(p) + nrm(g) * nrm(p) ** 2)
    return float(res / (sep * nrm(p))), float(rel_res)


@pytest.mark.parametrize("case", sorted(ISSUE21))
def test_issue21_classes_agree_with_scipy(case):
    """quadctl.care against scipy.linalg.solve_continuous_are (QZ on the
    extended pencil) on the classes of issue 21.

    Tolerances, none of them fitted to the outcome:

    - quadctl's relative residual (the norm-product one it reports, and
      the same re-evaluated here in long double with an exact G, plus the
      bound on that evaluation's own rounding) at most 1e-12, the issue's
      acceptance, and its closed loop Hurwitz;
    - |P_quadctl - P_scipy|_F / |P|_F at most twice the sum of the two
      first-order forward-error bounds (``forward_error_bound``: residual
      over sep(F)), i.e. the two solutions differ by no more than their
      residuals allow; the factor 2 covers the second-order term. Where a
      solver is inaccurate (scipy on the stiff CAREX 2.7: its residual
      against the terms summed is 1.7e-11 at eps = 1e-6) its own bound
      says so and the comparison is that loose, no looser. On CAREX 2.2
      the bound is weak (1e-5 to 1e-1 for e = 1e-8 to 1e-12: the terms
      of size ||G|| ||P||^2 cancel, so rounding-level residuals are large
      against sep(F) ||P||), while the two solutions agree to 1.1e-8 to
      1.9e-9 (e = 1e-8, 1e-12): the residual assertions carry it there;
    - where the collection gives the exact X (CAREX 2.5), P within
      twice quadctl's bound of it.
    """
    a, b, q, r, x = ISSUE21[case]()
    res = quadctl.care(a, b, q, r, full_output=True)
    p_scipy = scipy.linalg.solve_continuous_are(a, b, q, r)
    g = exact_g(b, r)
    f = np.asarray(a - g @ res.P, dtype=float)
    assert np.all(np.linalg.eigvals(f).real < 0)
    n = a.shape[0]
    sep = np.linalg.svd(np.kron(np.eye(n), f.T) + np.kron(f.T, np.eye(n)), compute_uv=False).min()
    e_quad, rel_quad = forward_error_bound(a, q, g, res.P, sep)
    e_scipy, rel_scipy = forward_error_bound(a, q, g, p_scipy, sep)
    err = np.linalg.norm(res.P - p_scipy) / np.linalg.norm(res.P)
    print(
        f"{case}: residual {res.residual:.1e} (long double {rel_quad:.1e}, scipy {rel_scipy:.1e}); "
        f"|P - P_scipy| / |P| = {err:.1e}, bounds {e_quad:.1e} + {e_scipy:.1e}; sep {sep:.1e}"
    )
    assert res.residual <= 1e-12
    assert rel_quad <= 1e-12
    assert err <= 2 * (e_quad + e_scipy)
    np.testing.assert_array_equal(res.P, res.P.T)
    if x is not None:
        err_x = np.linalg.norm(res.P - x) / np.linalg.norm(x)
        assert err_x <= 2 * e_quad, (err_x, e_quad)
