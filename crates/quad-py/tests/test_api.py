"""The Python surface: documentation, stubs, and robustness against bad
input (no Rust panic reaches Python)."""

import ast
import inspect
import pathlib
import pydoc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import quadctl

STUB = pathlib.Path(quadctl.__file__).with_name("_quadctl.pyi")


def public_objects():
    for name in quadctl.__all__:
        obj = getattr(quadctl, name)
        if isinstance(obj, (list, tuple, int, str)):
            continue
        yield name, obj


def members(cls):
    for name, raw in vars(cls).items():
        if name.startswith("_"):
            continue
        yield name, getattr(cls, name)


def test_everything_public_has_a_docstring():
    missing = []
    for name, obj in public_objects():
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for m, v in members(obj):
                if not (getattr(v, "__doc__", None) or "").strip() or (v.__doc__ or "").startswith("staticmethod("):
                    missing.append(f"{name}.{m}")
    assert not missing, missing


def test_help_reads_well():
    for name, obj in public_objects():
        text = pydoc.render_doc(obj, renderer=pydoc.plaintext)
        assert name in text
        assert "quadctl._quadctl" not in text.splitlines()[0] or inspect.isclass(obj), text.splitlines()[0]
    text = pydoc.render_doc(quadctl.care, renderer=pydoc.plaintext)
    assert "care(A, B, Q, R, *, full_output=False" in text and "CareError" in text
    text = pydoc.render_doc(quadctl.Lqr, renderer=pydoc.plaintext)
    assert "Lqr(params, Q=None, R=None, *, weights='thesis')" in text
    assert "update(self, /, t, state, reference=None)" in text  # inherited from Controller
    assert quadctl.Params.__module__ == "quadctl" and quadctl.care.__module__ == "quadctl"


def test_docstring_examples_run():
    """Every ``>>>`` example in the module's docstrings is a doctest."""
    import doctest

    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = []
    seen = set()
    for name, obj in [("quadctl", quadctl)] + list(public_objects()):
        targets = [(name, obj)]
        if inspect.isclass(obj):
            targets += [(f"{name}.{m}", v) for m, v in members(obj)]
        for tname, t in targets:
            doc = getattr(t, "__doc__", None)
            if not doc or ">>>" not in doc or id(doc) in seen:
                continue
            seen.add(id(doc))
            tests.append(doctest.DocTestParser().get_doctest(doc, {}, tname, None, 0))
    assert len(tests) >= 15
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, res


def stub_tree():
    return ast.parse(STUB.read_text())


def test_stubs_cover_the_module():
    tree = stub_tree()
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    all_node = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "__all__")
    stub_all = {e.value for e in all_node.value.elts}
    runtime = {n for n in dir(quadctl._ext) if not n.startswith("_")}
    assert stub_all == runtime
    for name in runtime:
        obj = getattr(quadctl, name)
        if inspect.isclass(obj):
            assert name in classes, name
            if issubclass(obj, BaseException):
                continue
            stub_members = set()
            for n in classes[name].body:
                if isinstance(n, ast.FunctionDef):
                    stub_members.add(n.name)
                elif isinstance(n, ast.AnnAssign):
                    stub_members.add(n.target.id)
            want = {m for m, _ in members(obj)}
            assert want <= stub_members, (name, want - stub_members)
            extra = {m for m in stub_members - want if not m.startswith("__")}
            inherited = {m for base in obj.__mro__[1:] for m in vars(base)}
            assert extra <= inherited, (name, extra)
        elif callable(obj):
            assert name in functions, name


def stub_names(f):
    a = f.args
    names = [x.arg for x in a.posonlyargs + a.args]
    if a.vararg:
        names.append(a.vararg.arg)
    names += [x.arg for x in a.kwonlyargs]
    if a.kwarg:
        names.append(a.kwarg.arg)
    return names


def test_stub_signatures_match_runtime():
    tree = stub_tree()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and hasattr(quadctl._ext, node.name):
            rt = inspect.signature(getattr(quadctl._ext, node.name))
            assert stub_names(node) == list(rt.parameters), node.name
        if isinstance(node, ast.ClassDef) and hasattr(quadctl._ext, node.name):
            cls = getattr(quadctl._ext, node.name)
            for f in node.body:
                if not isinstance(f, ast.FunctionDef) or f.name.startswith("__") and f.name != "__init__":
                    continue
                if any(isinstance(d, ast.Attribute) or getattr(d, "id", "") == "property" for d in f.decorator_list):
                    continue
                target = cls if f.name == "__init__" else getattr(cls, f.name, None)
                if target is None:
                    continue
                try:
                    rt = inspect.signature(target)
                except ValueError:
                    continue
                names = [n for n in stub_names(f) if n != "self"]
                assert names == [p for p in rt.parameters if p != "self"], (node.name, f.name)


def test_package_is_typed():
    assert STUB.with_name("py.typed").exists()


# --- robustness ---------------------------------------------------------------------

JUNK = st.one_of(
    st.none(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=20),
    st.builds(lambda n, m: np.full((n, m), 1e308), st.integers(0, 13), st.integers(0, 13)),
    st.builds(lambda n: np.zeros(n, dtype=complex), st.integers(0, 13)),
    st.just(np.zeros(12)),
    st.just(np.zeros((12, 12))),
    st.just(np.zeros(4)),
    st.just(np.eye(4)),
    st.just(object()),
)

P = quadctl.Params.belkheiri2012()


def calls(a, b, c, d):
    yield lambda: quadctl.care(a, b, c, d)
    yield lambda: quadctl.dynamics(P, a, b)
    yield lambda: quadctl.rk4_step(P, a, b, 0.01)
    yield lambda: quadctl.rk4_rollout(P, a, b, 0.01, steps=3)
    yield lambda: quadctl.rigid_dynamics(P, a, b)
    yield lambda: quadctl.rigid_rk4_step(P, a, b, 0.01)
    yield lambda: quadctl.rigid_plant_step(P, a, b, c, 0.01)
    yield lambda: quadctl.rigid_to_euler(a, b)
    yield lambda: quadctl.euler_from_quaternion(a, b)
    yield lambda: quadctl.rigid_from_euler(a)
    yield lambda: quadctl.linearize(P, a, b)
    yield lambda: quadctl.allocate(P, a)
    yield lambda: quadctl.Lqr(P, a, b)
    yield lambda: quadctl.Lqr(P).update(0.0, a, b)
    yield lambda: quadctl.Nmpc(P, 5, Q=a).update(0.0, np.zeros(12), b)
    yield lambda: quadctl.Nmpc(P, 5).solve(a, b)
    yield lambda: quadctl.Reference(a, b)
    yield lambda: quadctl.Trajectory.circle(a, 1.0, 1.0)
    yield lambda: quadctl.Trajectory.steps(a)
    yield lambda: quadctl.Disturbance(a, b, c)
    yield lambda: quadctl.Params(1.0, a, P.rotors)
    yield lambda: quadctl.FlLqr(P, a)
    yield lambda: quadctl.Adapter(P).normalize(a)
    yield lambda: quadctl.Adapter(P).ctbr(a, b)
    yield lambda: quadctl.Adapter(P).thrust_attitude_from_force(a, b, c)
    yield lambda: quadctl.RateLoop(P, kp=a).torque(b, c, d, dt=1e-3)
    yield lambda: quadctl.DisturbanceObserver(P).update(0.01, a, b, c, d)
    yield lambda: quadctl.HoverThrustEstimator(P, gate=a).fuse(b, c)


@given(JUNK, JUNK, JUNK, JUNK)
def test_junk_raises_type_or_value_errors_only(a, b, c, d):
    for f in calls(a, b, c, d):
        try:
            f()
        except (TypeError, ValueError, ArithmeticError, OverflowError):
            pass
