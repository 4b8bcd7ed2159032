"""quadctl: quadrotor flight control from the quad workspace.

The numerical work is done by the Rust crates ``quad-model``,
``quad-control`` and ``quad-sim``; this package is their Python face
(numpy arrays in and out). Start with ``help(quadctl.Params)``,
``help(quadctl.care)``, ``help(quadctl.Lqr)``, ``help(quadctl.Nmpc)`` and
``help(quadctl.simulate)``.

Conventions: SI units, radians. State ``[x, y, z, vx, vy, vz, phi, theta,
psi, p, q, r]`` (world frame z up, Z-Y-X Euler angles, body rates); wrench
``[T, tau_x, tau_y, tau_z]``; rotor commands are angular speeds in rad/s.

Errors: invalid parameters, shapes and values raise ``ValueError``, wrong
types and dtypes ``TypeError`` (the message names the argument); a Riccati
equation without a stabilizing solution raises :class:`CareError` (a
``ValueError`` subclass with a ``kind`` attribute), a quaternion that
carries no attitude :class:`QuaternionError` (likewise).

The rigid body on SO(3) (``rigid_*``, state ``[x, y, z, vx, vy, vz, qw,
qx, qy, qz, p, q, r]``) renormalizes any other finite quaternion, as the
Rust core does (:func:`unit_quaternion`).

>>> import numpy as np, quadctl
>>> p = quadctl.Params.belkheiri2012()
>>> A, B, trim = quadctl.hover_linearization(p)
>>> K, P = quadctl.lqr(A, B, np.eye(12), np.eye(4))
>>> bool(np.all(np.linalg.eigvals(A - B @ K).real < 0))
True
"""

from . import _quadctl as _ext
from ._quadctl import *  # noqa: F401,F403
from ._quadctl import __version__  # noqa: F401

STATE_LABELS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")
"""Names of the 12 state components, in order."""

WRENCH_LABELS = ("T", "tau_x", "tau_y", "tau_z")
"""Names of the 4 wrench components, in order."""

from ._sweep import RayExecutor, SweepError, SweepResult, sweep, trace_path, trace_table  # noqa: E402

__all__ = sorted(
    [name for name in dir(_ext) if not name.startswith("_")]
    + ["STATE_LABELS", "WRENCH_LABELS", "sweep", "SweepResult", "SweepError", "RayExecutor"]
    + ["trace_path", "trace_table"]
)

# Show the public package, not the private extension module, in help() and
# tracebacks.
for _name in __all__:
    _obj = globals()[_name]
    if callable(_obj) and getattr(_obj, "__module__", None) == "quadctl._quadctl":
        try:
            _obj.__module__ = "quadctl"
        except (AttributeError, TypeError):
            pass
del _name, _obj
