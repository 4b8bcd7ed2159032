"""Type stubs of the quadctl extension module (Rust, pyo3).

Arrays are float64 ndarrays; arguments typed ``ArrayLike`` accept any
real-valued array-like of the documented shape (a float64 array of that
shape is read without a copy).
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Literal, Optional, Protocol, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike
Spin = Literal["ccw", "cw"]
Plane = Literal["xy", "xz", "yz"]

__version__: str
NMPC_HORIZONS: List[int]
SCHEDULE_CAPACITY: int
SWEEP_METRIC_FIELDS: List[str]

__all__ = [
    "Adapter",
    "Aero",
    "Allocation",
    "Allocator",
    "Autopilot",
    "CareError",
    "CareResult",
    "Command",
    "Controller",
    "DecentralizedLqi",
    "DecentralizedLqr",
    "DelayError",
    "Disturbance",
    "DisturbanceObserver",
    "FlLqr",
    "Geometric",
    "HoverThrustEstimator",
    "InverseDynamics",
    "Limits",
    "Lqi",
    "Lqr",
    "MarginError",
    "NMPC_HORIZONS",
    "Nmpc",
    "ParameterError",
    "Params",
    "PidCascade",
    "QpError",
    "QuaternionError",
    "RateLoop",
    "Reference",
    "Rotor",
    "SCHEDULE_CAPACITY",
    "SWEEP_METRIC_FIELDS",
    "Scenario",
    "SimResult",
    "Supervisor",
    "Trajectory",
    "TvLqr",
    "allocate",
    "care",
    "dynamics",
    "dynamics_wrench",
    "euler_from_quaternion",
    "hover",
    "hover_linearization",
    "hover_margins",
    "linearize",
    "loop_margins",
    "lqr",
    "min_rate",
    "plant_step",
    "quaternion_from_euler",
    "rigid_dynamics",
    "rigid_from_euler",
    "rigid_plant_step",
    "rigid_rk4_step",
    "rigid_to_euler",
    "rk4_rollout",
    "rk4_step",
    "scenario_margins",
    "simulate",
    "state_at_rest",
    "unit_quaternion",
    "VecPlant",
]

class CareError(ValueError):
    """No (computable) stabilizing solution of the CARE."""

    kind: Literal[
        "non_finite_input",
        "invalid_option",
        "not_symmetric",
        "r_not_positive_definite",
        "q_not_positive_semidefinite",
        "imaginary_axis_eigenvalue",
        "not_stabilizable",
        "no_convergence",
        "inaccurate",
        "numerical_overflow",
    ]

class QpError(ArithmeticError):
    """The QP of an RTI step could not be solved."""

    kind: Literal["not_positive_definite", "non_finite"]
    stage: int
    what: Optional[str]

# --- model -------------------------------------------------------------------

class Rotor:
    def __init__(
        self,
        position: ArrayLike,
        spin: Spin,
        k_thrust: float,
        k_torque: float,
        speed_min: float,
        speed_max: float,
        inertia: float = 0.0,
        time_constant: Optional[float] = None,
    ) -> None: ...
    @property
    def position(self) -> F64: ...
    @property
    def spin(self) -> Spin: ...
    @property
    def k_thrust(self) -> float: ...
    @property
    def k_torque(self) -> float: ...
    @property
    def speed_min(self) -> float: ...
    @property
    def speed_max(self) -> float: ...
    @property
    def inertia(self) -> float: ...
    @property
    def time_constant(self) -> Optional[float]: ...

class Aero:
    def __init__(
        self,
        c_a: float = 0.0,
        c_b: float = 0.0,
        c_dx: float = 0.0,
        c_dy: float = 0.0,
        rho: float = 0.0,
        c_drag: float = 0.0,
        area: float = 0.0,
        quadratic: Optional[ArrayLike] = None,
    ) -> None: ...
    @staticmethod
    def none() -> Aero: ...
    @staticmethod
    def thesis_typical() -> Aero: ...
    @staticmethod
    def beniak2016() -> Aero: ...
    @property
    def c_a(self) -> float: ...
    @property
    def c_b(self) -> float: ...
    @property
    def c_dx(self) -> float: ...
    @property
    def c_dy(self) -> float: ...
    @property
    def rho(self) -> float: ...
    @property
    def c_drag(self) -> float: ...
    @property
    def area(self) -> float: ...
    @property
    def quadratic(self) -> F64: ...

class Params:
    def __init__(
        self,
        mass: float,
        inertia: ArrayLike,
        rotors: Sequence[Rotor],
        com: Optional[ArrayLike] = None,
        gravity: float = 9.81,
        aero: Optional[Aero] = None,
    ) -> None: ...
    @staticmethod
    def belkheiri2012() -> Params: ...
    @staticmethod
    def belkheiri2012_with_drag() -> Params: ...
    @staticmethod
    def beniak2016() -> Params: ...
    @staticmethod
    def beniak2016_hoverable() -> Params: ...
    @staticmethod
    def symmetric_plus(
        mass: float,
        inertia: ArrayLike,
        arm: float,
        k_thrust: float,
        k_torque: float,
        speed_min: float,
        speed_max: float,
        rotor_inertia: float = 0.0,
        time_constant: Optional[float] = None,
    ) -> Params: ...
    @staticmethod
    def symmetric_x(
        mass: float,
        inertia: ArrayLike,
        arm: float,
        k_thrust: float,
        k_torque: float,
        speed_min: float,
        speed_max: float,
        rotor_inertia: float = 0.0,
        time_constant: Optional[float] = None,
    ) -> Params: ...
    @staticmethod
    def asymmetric(
        k_thrust: float = 1.6e-5,
        k_torque: float = 3.2e-6,
        speed_min: float = 150.0,
        speed_max: float = 500.0,
        rotor_inertia: float = 0.001,
        *,
        gravity: float = 9.8,
        aero: Optional[Aero] = None,
        **geometry: float,
    ) -> Params: ...
    def replace(
        self,
        *,
        mass: Optional[float] = None,
        inertia: Optional[ArrayLike] = None,
        com: Optional[ArrayLike] = None,
        gravity: Optional[float] = None,
        rotors: Optional[Sequence[Rotor]] = None,
        aero: Optional[Aero] = None,
    ) -> Params: ...
    @property
    def mass(self) -> float: ...
    @property
    def gravity(self) -> float: ...
    @property
    def inertia(self) -> F64: ...
    @property
    def com(self) -> F64: ...
    @property
    def rotors(self) -> List[Rotor]: ...
    @property
    def aero(self) -> Aero: ...
    @property
    def effectiveness(self) -> F64: ...
    @property
    def speed_min(self) -> F64: ...
    @property
    def speed_max(self) -> F64: ...
    @property
    def hover_wrench(self) -> F64: ...
    def hover(self) -> F64: ...
    def wrench(self, rotor_speeds: ArrayLike) -> F64: ...
    def rotor_momentum(self, rotor_speeds: ArrayLike) -> float: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def __eq__(self, other: object) -> bool: ...

class Disturbance:
    def __init__(
        self,
        force: Optional[ArrayLike] = None,
        torque: Optional[ArrayLike] = None,
        wind: Optional[ArrayLike] = None,
    ) -> None: ...
    @property
    def force(self) -> F64: ...
    @property
    def torque(self) -> F64: ...
    @property
    def wind(self) -> F64: ...

def dynamics(
    params: Params, state: ArrayLike, rotor_speeds: ArrayLike, disturbance: Optional[Disturbance] = None
) -> F64: ...
def dynamics_wrench(
    params: Params,
    state: ArrayLike,
    wrench: ArrayLike,
    rotor_momentum: float = 0.0,
    disturbance: Optional[Disturbance] = None,
) -> F64: ...
def rk4_step(
    params: Params,
    state: ArrayLike,
    rotor_speeds: ArrayLike,
    dt: float,
    disturbance: Optional[Disturbance] = None,
) -> F64: ...
def rk4_rollout(
    params: Params,
    state: ArrayLike,
    rotor_speeds: ArrayLike,
    dt: float,
    steps: Optional[int] = None,
    disturbance: Optional[Disturbance] = None,
) -> F64: ...
def plant_step(
    params: Params,
    state: ArrayLike,
    rotor_speeds: ArrayLike,
    command: ArrayLike,
    dt: float,
    disturbance: Optional[Disturbance] = None,
) -> Tuple[F64, F64]: ...
def linearize(
    params: Params,
    state: ArrayLike,
    rotor_speeds: Optional[ArrayLike] = None,
    *,
    wrench: Optional[ArrayLike] = None,
    rotor_momentum: float = 0.0,
    disturbance: Optional[Disturbance] = None,
) -> Tuple[F64, F64]: ...
def hover(params: Params) -> F64: ...
def hover_linearization(params: Params) -> Tuple[F64, F64, F64]: ...
def state_at_rest(position: Optional[ArrayLike] = None, yaw: float = 0.0) -> F64: ...

# --- the rigid body on SO(3) ----------------------------------------------------
#
# Rigid-body state (13,): [x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r],
# the attitude a quaternion [w, x, y, z] (Hamilton, body to world). One
# policy for every quaternion argument, quad-model's own
# (quad_model::attitude): a finite quaternion whose largest component is at
# least the float64 epsilon is renormalized (sign kept, rotation unchanged);
# zero, subnormal and smaller ones raise QuaternionError, NaN and infinity
# ValueError.

class QuaternionError(ValueError):
    """A quaternion that gives no attitude (zero, subnormal, or its largest
    component below epsilon: ``kind == "degenerate"``), or a rigid state off
    the unit sphere (``kind == "not_unit"``). ``norm`` is its norm."""

    kind: Literal["degenerate", "not_unit"]
    norm: float

def rigid_from_euler(state: ArrayLike) -> F64:
    """The rigid state (13,) of the Euler state (12,); (k, 12) gives (k, 13)."""
def rigid_to_euler(state: ArrayLike, near: Optional[ArrayLike] = None) -> F64:
    """The Euler state (12,) of the rigid state (13,), on the canonical
    ranges or on the branch nearest the angles ``near`` (3,); batched."""
def quaternion_from_euler(euler: ArrayLike) -> F64:
    """The unit quaternion [w, x, y, z] of Z-Y-X Euler angles [phi, theta, psi]."""
def euler_from_quaternion(quaternion: ArrayLike, near: Optional[ArrayLike] = None) -> F64:
    """Euler angles [phi, theta, psi] of a quaternion (renormalized), as
    :func:`rigid_to_euler`."""
def unit_quaternion(quaternion: ArrayLike) -> F64:
    """The quaternion renormalized by the policy every SO(3) function applies."""
def rigid_dynamics(
    params: Params, state: ArrayLike, rotor_speeds: ArrayLike, disturbance: Optional[Disturbance] = None
) -> F64:
    """Derivative (13,) of the rigid state; batched like :func:`dynamics`."""
def rigid_rk4_step(
    params: Params,
    state: ArrayLike,
    rotor_speeds: ArrayLike,
    dt: float,
    disturbance: Optional[Disturbance] = None,
) -> F64:
    """One RK4 step on SO(3), quaternion renormalized; batched like :func:`rk4_step`."""
def rigid_plant_step(
    params: Params,
    state: ArrayLike,
    rotor_speeds: ArrayLike,
    command: ArrayLike,
    dt: float,
    disturbance: Optional[Disturbance] = None,
) -> Tuple[F64, F64]:
    """:func:`plant_step` on SO(3): ``(state (13,), rotor_speeds (4,))``."""

# --- Riccati -------------------------------------------------------------------

class CareResult:
    @property
    def P(self) -> F64: ...
    @property
    def K(self) -> F64: ...
    @property
    def sign_iterations(self) -> int: ...
    @property
    def iterations(self) -> int: ...
    @property
    def refinement_steps(self) -> int: ...
    @property
    def blocks(self) -> int: ...
    @property
    def residual(self) -> float: ...

@overload
def care(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    *,
    full_output: Literal[False] = False,
    max_sign_iterations: Optional[int] = None,
    sign_tol: Optional[float] = None,
    scaling: Optional[Literal["determinant", "frobenius", "none"]] = None,
    balance: Optional[bool] = None,
    decouple: Optional[bool] = None,
    max_refinement_steps: Optional[int] = None,
    max_lyapunov_iterations: Optional[int] = None,
    residual_target: Optional[float] = None,
    max_residual: Optional[float] = None,
    symmetry_tol: Optional[float] = None,
) -> F64: ...
@overload
def care(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    *,
    full_output: Literal[True],
    max_sign_iterations: Optional[int] = None,
    sign_tol: Optional[float] = None,
    scaling: Optional[Literal["determinant", "frobenius", "none"]] = None,
    balance: Optional[bool] = None,
    decouple: Optional[bool] = None,
    max_refinement_steps: Optional[int] = None,
    max_lyapunov_iterations: Optional[int] = None,
    residual_target: Optional[float] = None,
    max_residual: Optional[float] = None,
    symmetry_tol: Optional[float] = None,
) -> CareResult: ...
def lqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> Tuple[F64, F64]: ...

# --- references and trajectories -----------------------------------------------

class Reference:
    def __init__(
        self,
        position: Optional[ArrayLike] = None,
        velocity: Optional[ArrayLike] = None,
        acceleration: Optional[ArrayLike] = None,
        yaw: float = 0.0,
        *,
        jerk: Optional[ArrayLike] = None,
        snap: Optional[ArrayLike] = None,
        yaw_rate: float = 0.0,
        yaw_acceleration: float = 0.0,
    ) -> None: ...
    @property
    def position(self) -> F64: ...
    @property
    def velocity(self) -> F64: ...
    @property
    def acceleration(self) -> F64: ...
    @property
    def jerk(self) -> F64: ...
    @property
    def snap(self) -> F64: ...
    @property
    def yaw(self) -> float: ...
    @property
    def yaw_rate(self) -> float: ...
    @property
    def yaw_acceleration(self) -> float: ...
    def state_vector(self) -> F64: ...

ReferenceLike = Union[Reference, ArrayLike, None]
Entry = Union[Tuple[float, ArrayLike], Tuple[float, ArrayLike, float]]

class Trajectory:
    @staticmethod
    def setpoint(position: ArrayLike, yaw: float = 0.0) -> Trajectory: ...
    @staticmethod
    def steps(steps: Sequence[Entry], end_time: Optional[float] = None) -> Trajectory: ...
    @staticmethod
    def min_jerk(waypoints: Sequence[Entry]) -> Trajectory: ...
    @staticmethod
    def circle(
        centre: ArrayLike,
        radius: float,
        angular_speed: float,
        plane: Plane = "xy",
        *,
        initial_phase: float = 0.0,
        reverse: bool = False,
        ramp: float = 0.0,
    ) -> Trajectory: ...
    @staticmethod
    def lemniscate(
        centre: ArrayLike,
        half_width: float,
        half_height: float,
        period: float,
        plane: Plane = "xy",
        *,
        initial_phase: float = 0.0,
        reverse: bool = False,
        ramp: float = 0.0,
    ) -> Trajectory: ...
    @staticmethod
    def flip(
        start: ArrayLike,
        start_time: float = 0.0,
        *,
        flip_time: float = 1.0,
        climb_time: float = 0.5,
        beta: float = -0.7,
        heading: float = 0.0,
        gravity: float = 9.81,
    ) -> Trajectory: ...
    @staticmethod
    def belkheiri_steps() -> Trajectory: ...
    @staticmethod
    def belkheiri_smooth() -> Trajectory: ...
    @staticmethod
    def beniak_circle(smooth: bool = False, *, lift_off: float = 0.2, transition: float = 0.5) -> Trajectory: ...
    @staticmethod
    def beniak_eight(smooth: bool = False, *, lift_off: float = 0.2, transition: float = 0.5) -> Trajectory: ...
    @staticmethod
    def beniak_lap_end() -> float: ...
    def sample(self, t: float) -> Reference: ...
    def sample_many(self, times: ArrayLike) -> Dict[str, F64]: ...
    @property
    def duration(self) -> Optional[float]: ...
    @property
    def name(self) -> str: ...

# --- control --------------------------------------------------------------------

class Limits:
    @property
    def low(self) -> List[bool]: ...
    @property
    def high(self) -> List[bool]: ...
    @property
    def roll_pitch_scaled(self) -> bool: ...
    @property
    def thrust_shifted(self) -> bool: ...
    @property
    def yaw_scaled(self) -> bool: ...
    @property
    def clipped(self) -> bool: ...
    @property
    def any(self) -> bool: ...
    def __bool__(self) -> bool: ...

class Command:
    @property
    def wrench(self) -> F64: ...
    @property
    def achieved(self) -> F64: ...
    @property
    def rotor_speeds(self) -> F64: ...
    @property
    def limits(self) -> Limits: ...

class Allocation:
    @property
    def rotor_speeds(self) -> F64: ...
    @property
    def achieved(self) -> F64: ...
    @property
    def roll_pitch_scale(self) -> float: ...
    @property
    def yaw_scale(self) -> float: ...
    @property
    def limits(self) -> Limits: ...

class Allocator:
    def __init__(self, params: Params) -> None: ...
    def allocate(self, wrench: ArrayLike) -> Allocation: ...

def allocate(params: Params, wrench: ArrayLike) -> Allocation: ...

class Controller:
    def update(self, t: float, state: ArrayLike, reference: ReferenceLike = None) -> Command: ...
    def wrench(self, t: float, state: ArrayLike, reference: ReferenceLike = None) -> F64: ...
    def reset(self) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def diagnostics(self) -> Dict[str, Any]: ...

class Geometric(Controller):
    def __init__(
        self,
        params: Params,
        kx: Optional[ArrayLike] = None,
        kv: Optional[ArrayLike] = None,
        kr: Optional[ArrayLike] = None,
        kw: Optional[ArrayLike] = None,
        *,
        gains: Literal["belkheiri", "beniak"] = "belkheiri",
        attitude_error: Literal["saturated", "paper"] = "saturated",
        min_lift: Optional[float] = 0.1,
    ) -> None: ...
    @property
    def gains(self) -> Dict[str, Any]: ...

class PidCascade(Controller):
    def __init__(
        self,
        params: Params,
        *,
        rate: float = 1000.0,
        attitude_rate: float = 250.0,
        position_rate: float = 100.0,
    ) -> None: ...
    @property
    def rates(self) -> Tuple[float, int, int]: ...

class Lqr(Controller):
    def __init__(
        self,
        params: Params,
        Q: Optional[ArrayLike] = None,
        R: Optional[ArrayLike] = None,
        *,
        weights: Literal["thesis", "belkheiri"] = "thesis",
    ) -> None: ...
    @property
    def gain(self) -> F64: ...
    @property
    def care_residual(self) -> float: ...

class DecentralizedLqr(Controller):
    def __init__(
        self,
        params: Params,
        Q: Optional[ArrayLike] = None,
        R: Optional[ArrayLike] = None,
        *,
        weights: Literal["thesis", "belkheiri"] = "thesis",
    ) -> None: ...
    @property
    def gain(self) -> F64: ...

class Lqi(Controller):
    """The LQR with the integrals of the x, y, z and yaw errors (LQI)."""
    def __init__(
        self,
        params: Params,
        Q: Optional[ArrayLike] = None,
        R: Optional[ArrayLike] = None,
        Qi: Optional[ArrayLike] = None,
        limits: Optional[ArrayLike] = None,
        *,
        weights: Literal["offset_free", "thesis", "belkheiri"] = "offset_free",
    ) -> None: ...
    @property
    def gain(self) -> F64: ...
    @property
    def care_residual(self) -> float: ...

class DecentralizedLqi(Controller):
    """The decentralized LQR with the same integrals, one CARE per hover block."""
    def __init__(
        self,
        params: Params,
        Q: Optional[ArrayLike] = None,
        R: Optional[ArrayLike] = None,
        Qi: Optional[ArrayLike] = None,
        limits: Optional[ArrayLike] = None,
        *,
        weights: Literal["offset_free", "thesis", "belkheiri"] = "offset_free",
    ) -> None: ...
    @property
    def gain(self) -> F64: ...
    @property
    def care_residual(self) -> float: ...

class FlLqr(Controller):
    def __init__(
        self,
        params: Params,
        gains: Union[Literal["belkheiri", "thesis", "agile"], ArrayLike, None] = None,
        *,
        weights: Optional[ArrayLike] = None,
        max_tilt: float = 0.6,
        min_lift: float = 0.1,
    ) -> None: ...
    @property
    def gains(self) -> F64: ...

class InverseDynamics(Controller):
    def __init__(
        self,
        params: Params,
        c1: float = 16.0,
        c2: float = 16.0,
        c3: float = 225.0,
        c4: float = 40.0,
        *,
        max_tilt: float = 0.6,
        min_lift: float = 0.1,
    ) -> None: ...
    @property
    def gains(self) -> List[float]: ...

class TvLqr(Controller):
    def __init__(
        self,
        params: Params,
        trajectory: Trajectory,
        initial: Optional[ArrayLike] = None,
        horizon: float = 5.0,
        *,
        Q: Optional[ArrayLike] = None,
        P: Optional[ArrayLike] = None,
        control_period: Optional[float] = None,
        plant_substeps: Optional[int] = None,
        max_iterations: Optional[int] = None,
        max_backtracks: Optional[int] = None,
        regularization: Optional[float] = None,
        max_regularization_increases: Optional[int] = None,
        speed_margin: Optional[float] = None,
        tolerance: Optional[float] = None,
    ) -> None: ...
    @property
    def control_period(self) -> float: ...
    @property
    def horizon(self) -> float: ...
    @property
    def gains(self) -> F64: ...
    @property
    def nominal_states(self) -> F64: ...
    @property
    def nominal_wrenches(self) -> F64: ...
    @property
    def report(self) -> Dict[str, Any]: ...

References = Union[Trajectory, Reference, Sequence[Reference], ArrayLike]

class Nmpc(Controller):
    def __init__(
        self,
        params: Params,
        horizon: int = 20,
        trajectory: Optional[Trajectory] = None,
        *,
        dt: Optional[float] = None,
        Q: Optional[ArrayLike] = None,
        R: Optional[ArrayLike] = None,
        rate: Optional[ArrayLike] = None,
        terminal: Union[Literal["lqr", "stage"], ArrayLike, None] = None,
        angle_limit: Optional[float] = None,
        angle_weight: Optional[float] = None,
        decision: Literal["wrench", "rotor_speeds"] = "wrench",
        wrench_lo: Optional[ArrayLike] = None,
        wrench_hi: Optional[ArrayLike] = None,
        attitude: Literal["level", "flat"] = "level",
        max_iterations: Optional[int] = None,
        max_backtracks: Optional[int] = None,
        tolerance: Optional[float] = None,
        method: Optional[Literal["two_metric", "spg", "fista", "rti"]] = None,
        step_rule: Optional[Literal["bb", "barzilai_borwein", "armijo"]] = None,
        memory: Optional[int] = None,
        armijo: Optional[float] = None,
        step_min: Optional[float] = None,
        step_max: Optional[float] = None,
        disturbance: Optional[Disturbance] = None,
        sqp_iterations: Optional[int] = None,
        qp_iterations: Optional[int] = None,
    ) -> None: ...
    @property
    def horizon(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def config(self) -> Dict[str, Any]: ...
    def set_problem(self, state: ArrayLike, references: References, t0: float = 0.0) -> None: ...
    def solve(
        self, state: ArrayLike, references: References, t0: float = 0.0, *, warm_start: bool = True
    ) -> Dict[str, Any]: ...
    def cost(self, inputs: ArrayLike) -> float: ...
    def cost_and_gradient(self, inputs: ArrayLike) -> Tuple[float, F64]: ...
    @property
    def inputs(self) -> F64: ...
    def set_inputs(self, inputs: ArrayLike) -> None: ...
    @property
    def predicted(self) -> F64: ...
    @property
    def report(self) -> Dict[str, Any]: ...
    @property
    def terminal_weight(self) -> F64: ...
    @property
    def bounds(self) -> Tuple[F64, F64]: ...
    @property
    def hover_input(self) -> F64: ...
    @property
    def scaling(self) -> F64: ...
    @property
    def last_diagnostics(self) -> Dict[str, Any]: ...

class Supervisor(Controller):
    def __init__(
        self,
        params: Params,
        primary: Controller,
        fallback: Controller,
        *,
        max_tilt: float = 1.0,
        recover_tilt: float = 0.3,
        dwell: float = 1.0,
        return_to_primary: bool = True,
        max_hold: float = 0.1,
    ) -> None: ...
    @property
    def status(self) -> Dict[str, Any]: ...

# --- setpoint levels, rate loop, estimators ------------------------------------

Level = Literal["rotor-speeds", "normalized-wrench", "ctbr", "thrust-attitude"]

class ParameterError(ValueError):
    """A numeric parameter out of its range; ``name`` names it as the Rust
    core does (``"dt"``, ``"integral_limit.y"``), ``value`` is the value
    given."""

    name: str
    value: float

class Adapter:
    def __init__(self, params: Params) -> None: ...
    @property
    def max_thrust(self) -> float: ...
    @property
    def max_torque(self) -> F64: ...
    def normalize(self, wrench: ArrayLike) -> F64: ...
    def wrench(self, normalized: ArrayLike) -> F64: ...
    def angular_acceleration(self, torque: ArrayLike, rates: ArrayLike) -> F64: ...
    def ctbr(self, wrench: ArrayLike, state: ArrayLike) -> Dict[str, Any]: ...
    def thrust_attitude(self, wrench: ArrayLike, state: ArrayLike) -> Dict[str, Any]: ...
    def thrust_attitude_from_force(
        self, force: ArrayLike, state: ArrayLike, reference: ReferenceLike = None
    ) -> Dict[str, Any]: ...
    def setpoint(self, level: Level, command: Command, state: ArrayLike) -> Dict[str, Any]: ...

class RateLoop:
    def __init__(
        self,
        params: Params,
        *,
        kp: Optional[ArrayLike] = None,
        ki: Optional[ArrayLike] = None,
        kd: Optional[ArrayLike] = None,
        integral_limit: Optional[ArrayLike] = None,
        derivative_cutoff: Optional[float] = None,
    ) -> None: ...
    def torque(
        self, rate_sp: ArrayLike, rates: ArrayLike, alpha_ff: Optional[ArrayLike] = None, *, dt: float
    ) -> F64: ...
    def integrate(
        self, rate_sp: ArrayLike, rates: ArrayLike, demanded: ArrayLike, allocation: Allocation, *, dt: float
    ) -> None: ...
    @property
    def integral(self) -> F64: ...
    @property
    def gains(self) -> Dict[str, Any]: ...
    def reset(self) -> None: ...

class Autopilot(Controller):
    def __init__(
        self,
        params: Params,
        outer: Controller,
        level: Level = "ctbr",
        *,
        rate: float = 1000.0,
        outer_rate: float = 100.0,
    ) -> None: ...
    @property
    def level(self) -> Level: ...
    @property
    def rates(self) -> Tuple[float, int]: ...

class DisturbanceObserver:
    def __init__(
        self,
        params: Params,
        *,
        force_bandwidth: Optional[float] = None,
        torque_bandwidth: Optional[float] = None,
        max_force: Optional[float] = None,
        max_torque: Optional[float] = None,
    ) -> None: ...
    def update(
        self, dt: float, x_from: ArrayLike, x_to: ArrayLike, wrench: ArrayLike, rotor_momentum: float = 0.0
    ) -> Disturbance: ...
    @property
    def force(self) -> F64: ...
    @property
    def torque(self) -> F64: ...
    @property
    def estimate(self) -> Disturbance: ...
    @property
    def config(self) -> Dict[str, float]: ...
    def reset(self) -> None: ...

class HoverThrustEstimator:
    def __init__(
        self,
        params: Optional[Params] = None,
        *,
        initial: Optional[float] = None,
        initial_std: Optional[float] = None,
        process_noise_std: Optional[float] = None,
        accel_var: Optional[float] = None,
        gate: Optional[float] = None,
        min: Optional[float] = None,
        max: Optional[float] = None,
        gravity: Optional[float] = None,
        unit: Optional[float] = None,
    ) -> None: ...
    def predict(self, dt: float) -> None: ...
    def fuse(self, acc_z: float, thrust_z: float) -> Dict[str, Any]: ...
    @property
    def hover_thrust(self) -> float: ...
    @property
    def variance(self) -> float: ...
    @property
    def accel_var(self) -> float: ...
    def reset(self) -> None: ...

# --- simulation -------------------------------------------------------------------

class Scenario:
    def __init__(
        self,
        name: str,
        plant: Params,
        trajectory: Trajectory,
        initial: Optional[ArrayLike] = None,
        duration: float = 10.0,
        *,
        believed: Optional[Params] = None,
        plant_rate: float = 1000.0,
        controller_rate: Optional[float] = None,
        record_rate: float = 100.0,
        motor_time_constant: Optional[float] = None,
        wind: Optional[ArrayLike] = None,
        noise: Union[Literal["typical", "none"], Dict[str, float], None] = None,
        fault: Optional[Tuple[int, float, float]] = None,
        stuck: Optional[Tuple[int, float, Optional[float]]] = None,
        sensor_faults: Optional[List[Tuple[float, float, Literal["stale", "nan"]]]] = None,
        floor: Optional[float] = None,
        max_distance: float = 50.0,
        settle: Union[bool, Tuple[float, float, float], None] = None,
        seed: int = 0,
        tuning: Literal["thesis", "belkheiri", "beniak"] = "thesis",
        state_delay: float = 0.0,
        command_delay: float = 0.0,
    ) -> None: ...
    @staticmethod
    def builtin(name: str) -> Scenario: ...
    @staticmethod
    def names() -> List[str]: ...
    @staticmethod
    def controller_names() -> List[str]: ...
    name: str
    @property
    def description(self) -> str: ...
    plant: Params
    believed: Params
    @property
    def initial(self) -> F64: ...
    @initial.setter
    def initial(self, value: ArrayLike) -> None: ...
    duration: float
    plant_rate: float
    controller_rate: Optional[float]
    record_rate: float
    motor_time_constant: Optional[float]
    @property
    def wind(self) -> F64: ...
    @wind.setter
    def wind(self, value: ArrayLike) -> None: ...
    @property
    def noise(self) -> Optional[Dict[str, float]]: ...
    @noise.setter
    def noise(self, value: Union[Literal["typical", "none"], Dict[str, float], None]) -> None: ...
    @property
    def fault(self) -> Optional[Tuple[int, float, float]]: ...
    @fault.setter
    def fault(self, value: Optional[Tuple[int, float, float]]) -> None: ...
    @property
    def stuck(self) -> Optional[Tuple[int, float, Optional[float]]]: ...
    @stuck.setter
    def stuck(self, value: Optional[Tuple[int, float, Optional[float]]]) -> None: ...
    @property
    def sensor_faults(self) -> List[Tuple[float, float, str]]: ...
    @sensor_faults.setter
    def sensor_faults(self, value: Optional[List[Tuple[float, float, Literal["stale", "nan"]]]]) -> None: ...
    @property
    def estimation(self) -> Optional[Tuple[str, str]]: ...
    @estimation.setter
    def estimation(self, value: Union[None, str, Tuple[str, str]]) -> None: ...
    @property
    def settle(self) -> Optional[Tuple[float, float, float]]: ...
    @settle.setter
    def settle(self, value: Union[bool, Tuple[float, float, float], None]) -> None: ...
    floor: Optional[float]
    max_distance: float
    seed: int
    state_delay: float
    command_delay: float
    @property
    def tuning(self) -> str: ...
    @tuning.setter
    def tuning(self, value: Literal["thesis", "belkheiri", "beniak"]) -> None: ...
    @property
    def controllers(self) -> List[str]: ...
    trajectory: Trajectory
    def copy(self) -> Scenario: ...

class SimResult:
    @property
    def t(self) -> F64: ...
    @property
    def state(self) -> F64: ...
    @property
    def measured(self) -> F64: ...
    @property
    def reference(self) -> F64: ...
    @property
    def reference_position(self) -> F64: ...
    @property
    def demanded(self) -> F64: ...
    @property
    def achieved(self) -> F64: ...
    @property
    def applied(self) -> F64: ...
    @property
    def rotor_command(self) -> F64: ...
    @property
    def rotor_speeds(self) -> F64: ...
    @property
    def wind(self) -> F64: ...
    @property
    def saturated(self) -> List[bool]: ...
    @property
    def iterations(self) -> F64: ...
    @property
    def solve_time(self) -> F64: ...
    @property
    def metrics(self) -> Optional[Dict[str, Any]]: ...
    @property
    def end(self) -> str: ...
    @property
    def completed(self) -> bool: ...
    @property
    def error(self) -> Optional[str]: ...
    @property
    def stop_time(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def controller_rate(self) -> float: ...
    @property
    def plant_rate(self) -> float: ...
    @property
    def wall_time(self) -> float: ...
    @property
    def real_time_factor(self) -> float: ...
    @property
    def scenario(self) -> str: ...
    @property
    def controller(self) -> str: ...
    @property
    def mcap(self) -> Optional[str]: ...
    def __len__(self) -> int: ...

class PythonController(Protocol):
    """What :func:`simulate` accepts besides names and quadctl controllers."""

    def update(self, t: float, state: F64, reference: Reference) -> Union[Command, ArrayLike, Dict[str, Any]]: ...

class DelayError(ValueError):
    """A negative, non-finite or too long transport delay; ``which`` is
    ``"state"`` or ``"command"``, ``value`` the delay given (s)."""

    which: Literal["state", "command"]
    value: float

class MarginError(ValueError):
    """Stability margins that cannot be computed."""

    kind: Literal[
        "non_finite",
        "bad_rate",
        "bad_time_constant",
        "mixed_motor_lag",
        "bad_options",
        "unstable",
        "numerical",
        "model",
    ]
    value: Optional[float]

def loop_margins(
    a: ArrayLike,
    b: ArrayLike,
    k: ArrayLike,
    rate: float,
    *,
    motor_time_constant: Optional[float] = None,
) -> Dict[str, Any]:
    """Loop-at-a-time gain, phase and delay margins of ``u = -K x``
    sampled at ``rate`` Hz with a zero-order hold."""

def min_rate(
    a: ArrayLike,
    b: ArrayLike,
    k: ArrayLike,
    rate: float,
    *,
    motor_time_constant: Optional[float] = None,
) -> Optional[float]:
    """The lowest controller rate at which the sampled loop is stable."""

def hover_margins(params: Params, k: ArrayLike, rate: float) -> Dict[str, Any]:
    """Margins of ``K`` (4, 12) on the hover loop of ``params``."""

def scenario_margins(scenario: Scenario, controller: str) -> Optional[Dict[str, Any]]:
    """Margins of a linear controller (``"lqr"``, ``"dlqr"``) in a scenario."""

def simulate(
    scenario: Scenario,
    controller: Union[str, Controller, PythonController],
    *,
    controller_rate: Optional[float] = None,
    mcap: Union[str, os.PathLike[str], None] = None,
    reset: bool = True,
) -> SimResult: ...

class VecPlant:
    OBSERVATION_SIZE: int
    reasons: List[str]
    termination_penalty: float
    def __init__(
        self,
        num_envs: int,
        *,
        task: Literal["hover", "track", "min-jerk"] = "hover",
        action: Literal["rotor-speeds", "normalized-wrench", "ctbr"] = "ctbr",
        observation: Literal["state", "estimate"] = "state",
        sensors: Optional[Literal["mocap", "gps"]] = None,
        scenario: Union[str, Scenario, None] = None,
        control_rate: float = 100.0,
        episode_duration: Optional[float] = None,
        dispersion: Optional[Dict[str, float]] = None,
        start: Optional[Dict[str, Any]] = None,
        max_rates: Optional[ArrayLike] = None,
        threads: int = 0,
        seed: int = 0,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def observation(self) -> Literal["state", "estimate"]: ...
    @property
    def bytes_per_vehicle(self) -> int: ...
    @property
    def substeps(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def max_episode_steps(self) -> int: ...
    def reset(self, seed: Optional[int] = None) -> F64: ...
    def step(
        self, actions: ArrayLike
    ) -> Tuple[F64, F64, npt.NDArray[np.bool_], npt.NDArray[np.bool_], npt.NDArray[np.uint8]]: ...
    def states(self) -> F64: ...
    def rotor_speeds(self) -> F64: ...
    def times(self) -> F64: ...
    def masses(self) -> F64: ...
    def episodes(self) -> List[int]: ...
    def command_delays(self) -> List[int]: ...
