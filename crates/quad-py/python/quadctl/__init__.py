"""quadctl: quadrotor flight control from the quad workspace.

The numerical work is done by the Rust crates ``quad-model``,
``quad-control`` and ``quad-sim``; this package is their Python face
(numpy arrays in and out). See ``help(quadctl.Params)``,
``help(quadctl.care)``, ``help(quadctl.simulate)`` and the README of
``crates/quad-py``.

State order: ``[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`` (world z up,
Z-Y-X Euler angles, body rates). Wrench: ``[T, tau_x, tau_y, tau_z]``.
Rotor commands are angular speeds in rad/s.
"""

from ._quadctl import *  # noqa: F401,F403
from ._quadctl import __version__  # noqa: F401
from . import _quadctl as _ext

__all__ = [name for name in dir(_ext) if not name.startswith("_")]

STATE_LABELS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")
"""Names of the 12 state components, in order."""

WRENCH_LABELS = ("T", "tau_x", "tau_y", "tau_z")
"""Names of the 4 wrench components, in order."""

__all__ += ["STATE_LABELS", "WRENCH_LABELS"]
