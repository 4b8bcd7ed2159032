//! Reference samples and trajectories.

use crate::convert::{
    array_any, guarded, rows_out, value_error, vec1_out, vec_out, vector, vector_or,
};
use crate::errors;
use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_control::reference::Reference as RRef;
use quad_control::trajectory::{
    self as tr, Beniak, BeniakShape, BeniakSmoothing, Circle, Flip, FlipShape, Lemniscate,
    MinJerkWaypoints, Plane, Setpoint, StepSchedule, Trajectory as RTraj, TrajectoryError,
    Waypoint,
};
use std::sync::Arc;

/// Largest number of steps or waypoints a Python-built schedule may hold.
pub const SCHEDULE_CAPACITY: usize = 64;

/// One sample of the desired motion: position, velocity, acceleration,
/// jerk, snap (world frame, m and s), yaw (rad), yaw rate and yaw
/// acceleration. Unset derivatives are zero (a hover).
///
/// >>> import quadctl
/// >>> r = quadctl.Reference([0.0, 0.0, 1.0], yaw=0.5)
/// >>> r.position.tolist(), r.yaw
/// ([0.0, 0.0, 1.0], 0.5)
#[pyclass(module = "quadctl", frozen, from_py_object)]
#[derive(Clone)]
pub struct Reference {
    pub inner: RRef<f64>,
}

#[pymethods]
impl Reference {
    #[new]
    #[pyo3(signature = (position = None, velocity = None, acceleration = None, yaw = 0.0, *, jerk = None, snap = None, yaw_rate = 0.0, yaw_acceleration = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        position: Option<&Bound<'_, PyAny>>,
        velocity: Option<&Bound<'_, PyAny>>,
        acceleration: Option<&Bound<'_, PyAny>>,
        yaw: f64,
        jerk: Option<&Bound<'_, PyAny>>,
        snap: Option<&Bound<'_, PyAny>>,
        yaw_rate: f64,
        yaw_acceleration: f64,
    ) -> PyResult<Self> {
        let z = Vector3::zeros();
        let r = RRef {
            position: vector_or::<3>(position, "position", z)?,
            velocity: vector_or::<3>(velocity, "velocity", z)?,
            acceleration: vector_or::<3>(acceleration, "acceleration", z)?,
            jerk: vector_or::<3>(jerk, "jerk", z)?,
            snap: vector_or::<3>(snap, "snap", z)?,
            yaw,
            yaw_rate,
            yaw_acceleration,
        };
        if !r.is_finite() {
            return Err(value_error("reference contains NaN or infinity"));
        }
        Ok(Self { inner: r })
    }

    /// Desired position (3,), m.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.position)
    }
    /// Desired velocity (3,), m/s.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.velocity)
    }
    /// Desired acceleration (3,), m/s^2.
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.acceleration)
    }
    /// Desired jerk (3,), m/s^3.
    #[getter]
    fn jerk<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.jerk)
    }
    /// Desired snap (3,), m/s^4.
    #[getter]
    fn snap<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.snap)
    }
    /// Desired yaw, rad.
    #[getter]
    fn yaw(&self) -> f64 {
        self.inner.yaw
    }
    /// Desired yaw rate, rad/s.
    #[getter]
    fn yaw_rate(&self) -> f64 {
        self.inner.yaw_rate
    }
    /// Desired yaw acceleration, rad/s^2.
    #[getter]
    fn yaw_acceleration(&self) -> f64 {
        self.inner.yaw_acceleration
    }
    /// The reference as a 12-state (roll, pitch, p, q zero; r = yaw rate).
    fn state_vector<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.state_vector())
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "Reference(position={:?}, velocity={:?}, acceleration={:?}, yaw={:?}, yaw_rate={:?})",
            r.position.as_slice(),
            r.velocity.as_slice(),
            r.acceleration.as_slice(),
            r.yaw,
            r.yaw_rate
        )
    }
}

/// A reference argument: a `Reference`, a position (3,) to hover at, or
/// `None` (hover at the origin).
pub fn reference_arg(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<RRef<f64>> {
    match obj {
        None => Ok(RRef::default()),
        Some(o) if o.is_none() => Ok(RRef::default()),
        Some(o) => {
            if let Ok(r) = o.cast::<Reference>() {
                return Ok(r.get().inner);
            }
            let p = vector::<3>(o, name).map_err(|e| {
                value_error(format!(
                    "{name} must be a quadctl.Reference or a position (3,): {}",
                    Python::attach(|py| e.value(py).to_string())
                ))
            })?;
            Ok(RRef::hover_at(p, 0.0))
        }
    }
}

/// A trajectory shared with quad-sim (`SharedTrajectory`).
pub type Shared = Arc<dyn RTraj<f64> + Send + Sync>;

/// A trajectory that the NMPC can own (a cheap clone of the shared one).
#[derive(Clone)]
pub struct SharedTraj(pub Shared);

impl RTraj<f64> for SharedTraj {
    fn sample(&self, t: f64) -> Result<RRef<f64>, TrajectoryError> {
        self.0.sample(t)
    }
    fn duration(&self) -> Option<f64> {
        self.0.duration()
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
}

/// A desired motion: time (s) -> :class:`Reference`, analytic up to snap.
///
/// Build one with a static constructor: :meth:`setpoint`, :meth:`steps`,
/// :meth:`min_jerk`, :meth:`circle`, :meth:`lemniscate`, :meth:`flip`, or a paper's
/// preset (:meth:`belkheiri_steps`, :meth:`belkheiri_smooth`,
/// :meth:`beniak_circle`, :meth:`beniak_eight`).
///
/// >>> import numpy as np, quadctl
/// >>> c = quadctl.Trajectory.circle([0, 0, 1], radius=2.0, angular_speed=0.5)
/// >>> float(np.linalg.norm(c.sample(3.0).velocity))
/// 1.0
/// >>> s = c.sample_many(np.linspace(0, 1, 5)); s["position"].shape
/// (5, 3)
#[pyclass(module = "quadctl", frozen)]
#[derive(Clone)]
pub struct Trajectory {
    pub inner: Shared,
    desc: String,
    recipe: Recipe,
}

/// An argument of a `Trajectory` constructor, as it was validated.
#[derive(Clone, Debug)]
pub enum Arg {
    F(f64),
    OptF(Option<f64>),
    B(bool),
    S(String),
    V3([f64; 3]),
    /// `(time, position, yaw)` entries of `steps` and `min_jerk`.
    Entries(Vec<(f64, [f64; 3], f64)>),
}

impl Arg {
    fn object<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(match self {
            Arg::F(v) => v.into_pyobject(py)?.into_any(),
            Arg::OptF(v) => v.into_pyobject(py)?.into_any(),
            Arg::B(v) => pyo3::types::PyBool::new(py, *v).to_owned().into_any(),
            Arg::S(v) => v.into_pyobject(py)?.into_any(),
            Arg::V3(v) => v.into_pyobject(py)?.into_any(),
            Arg::Entries(v) => v.clone().into_pyobject(py)?.into_any(),
        })
    }
}

fn v3(v: &Vector3<f64>) -> Arg {
    Arg::V3([v.x, v.y, v.z])
}

/// How a trajectory was made, kept so that it pickles (`__reduce__`
/// rebuilds it from the same validated numbers, so the copy samples the
/// same bits).
#[derive(Clone, Debug)]
pub enum Recipe {
    /// ``Trajectory.<constructor>(*args, **kwargs)``.
    Call(&'static str, Vec<Arg>, Vec<(&'static str, Arg)>),
    /// The trajectory of the shipped scenario of that name.
    Builtin(String),
}

/// The constructors [`Recipe::Call`] may name.
const CONSTRUCTORS: [&str; 10] = [
    "setpoint",
    "steps",
    "min_jerk",
    "circle",
    "lemniscate",
    "flip",
    "belkheiri_steps",
    "belkheiri_smooth",
    "beniak_circle",
    "beniak_eight",
];

fn call(ctor: &'static str, args: Vec<Arg>, kwargs: Vec<(&'static str, Arg)>) -> Recipe {
    debug_assert!(CONSTRUCTORS.contains(&ctor));
    Recipe::Call(ctor, args, kwargs)
}

/// Rebuilds a pickled :class:`Trajectory` (what its ``__reduce__`` names):
/// ``kind`` is a constructor of ``Trajectory`` called with ``args`` and
/// ``kwargs``, or ``"scenario"`` for the trajectory of the shipped scenario
/// ``args[0]``.
#[pyfunction]
pub fn _trajectory_restore<'py>(
    py: Python<'py>,
    kind: &str,
    args: &Bound<'py, pyo3::types::PyTuple>,
    kwargs: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    if kind == "scenario" {
        let name: String = args.get_item(0)?.extract()?;
        let s = guarded(|| quad_sim::catalog::scenario(&name).map_err(errors::sim))?;
        let t = Trajectory::from_shared(s.trajectory, Recipe::Builtin(name));
        return Ok(Bound::new(py, t)?.into_any());
    }
    if !CONSTRUCTORS.contains(&kind) {
        return Err(value_error(format!(
            "no Trajectory constructor {kind:?} (known: {})",
            CONSTRUCTORS.join(", ")
        )));
    }
    py.get_type::<Trajectory>()
        .getattr(kind)?
        .call(args, Some(kwargs))
}

fn plane(s: &str) -> PyResult<Plane> {
    match s.to_ascii_lowercase().as_str() {
        "xy" => Ok(Plane::XY),
        "xz" => Ok(Plane::XZ),
        "yz" => Ok(Plane::YZ),
        _ => Err(value_error(format!(
            "plane must be \"xy\", \"xz\" or \"yz\", got {s:?}"
        ))),
    }
}

fn entries(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<(f64, Vector3<f64>, f64)>> {
    let mut out = Vec::new();
    for (i, it) in obj
        .try_iter()
        .map_err(|_| {
            value_error(format!(
                "{what} must be a sequence of (time, position, yaw)"
            ))
        })?
        .enumerate()
    {
        let it = it?;
        let parts: Vec<Bound<'_, PyAny>> = it
            .try_iter()
            .map_err(|_| value_error(format!("{what}[{i}] must be (time, position[, yaw])")))?
            .collect::<PyResult<_>>()?;
        if !(2..=3).contains(&parts.len()) {
            return Err(value_error(format!(
                "{what}[{i}] must be (time, position[, yaw]), got {} items",
                parts.len()
            )));
        }
        let t: f64 = parts[0]
            .extract()
            .map_err(|_| value_error(format!("{what}[{i}] time must be a number")))?;
        let p = vector::<3>(&parts[1], &format!("{what}[{i}] position"))?;
        let yaw: f64 = match parts.get(2) {
            Some(y) => y
                .extract()
                .map_err(|_| value_error(format!("{what}[{i}] yaw must be a number")))?,
            None => 0.0,
        };
        out.push((t, p, yaw));
    }
    Ok(out)
}

impl Trajectory {
    /// A Python handle on a trajectory that Rust already holds, made as
    /// `recipe` says.
    pub fn from_shared(inner: Shared, recipe: Recipe) -> Self {
        let desc = format!("<{}>", inner.name());
        Self {
            inner,
            desc,
            recipe,
        }
    }

    /// How this trajectory was made.
    pub fn recipe(&self) -> &Recipe {
        &self.recipe
    }

    fn wrap<T: RTraj<f64> + Send + Sync + 'static>(t: T, desc: String, recipe: Recipe) -> Self {
        Self {
            inner: Arc::new(t),
            desc,
            recipe,
        }
    }
}

fn entries_arg(e: &[(f64, Vector3<f64>, f64)]) -> Arg {
    Arg::Entries(e.iter().map(|&(t, p, y)| (t, [p.x, p.y, p.z], y)).collect())
}

fn periodic_kwargs(initial_phase: f64, reverse: bool, ramp: f64) -> Vec<(&'static str, Arg)> {
    vec![
        ("initial_phase", Arg::F(initial_phase)),
        ("reverse", Arg::B(reverse)),
        ("ramp", Arg::F(ramp)),
    ]
}

fn sample_all(tr: &Shared, times: &[f64]) -> Result<Vec<RRef<f64>>, TrajectoryError> {
    times.iter().map(|&t| tr.sample(t)).collect()
}

#[pymethods]
impl Trajectory {
    /// Hover at ``position`` with heading ``yaw`` forever.
    #[staticmethod]
    #[pyo3(signature = (position, yaw = 0.0))]
    fn setpoint(position: &Bound<'_, PyAny>, yaw: f64) -> PyResult<Self> {
        let p = vector::<3>(position, "position")?;
        let s = Setpoint::new(p, yaw).map_err(errors::trajectory)?;
        Ok(Self::wrap(
            s,
            format!("setpoint({:?}, yaw={yaw:?})", p.as_slice()),
            call("setpoint", vec![v3(&p), Arg::F(yaw)], vec![]),
        ))
    }

    /// Timed steps: ``steps`` is a sequence of ``(time, position[, yaw])``
    /// with strictly increasing times (at most 64); the reference jumps to
    /// each and holds it. ``end_time`` sets :attr:`duration`.
    #[staticmethod]
    #[pyo3(signature = (steps, end_time = None))]
    fn steps(steps: &Bound<'_, PyAny>, end_time: Option<f64>) -> PyResult<Self> {
        let e = entries(steps, "steps")?;
        let v: Vec<Waypoint<f64>> = e.iter().map(|&(t, p, y)| Waypoint::new(t, p, y)).collect();
        let mut s = StepSchedule::<f64, SCHEDULE_CAPACITY>::new(&v).map_err(errors::trajectory)?;
        if let Some(end) = end_time {
            s = s.with_end_time(end).map_err(errors::trajectory)?;
        }
        let recipe = call("steps", vec![entries_arg(&e), Arg::OptF(end_time)], vec![]);
        Ok(Self::wrap(s, format!("steps({} entries)", v.len()), recipe))
    }

    /// Rest-to-rest minimum-jerk segments through ``waypoints``, a sequence
    /// of ``(time, position[, yaw])`` (at most 64).
    #[staticmethod]
    fn min_jerk(waypoints: &Bound<'_, PyAny>) -> PyResult<Self> {
        let e = entries(waypoints, "waypoints")?;
        let v: Vec<Waypoint<f64>> = e.iter().map(|&(t, p, y)| Waypoint::new(t, p, y)).collect();
        let s = MinJerkWaypoints::<f64, SCHEDULE_CAPACITY>::new(&v).map_err(errors::trajectory)?;
        let recipe = call("min_jerk", vec![entries_arg(&e)], vec![]);
        Ok(Self::wrap(
            s,
            format!("min_jerk({} waypoints)", v.len()),
            recipe,
        ))
    }

    /// A circle about ``centre`` of ``radius`` (m) at ``angular_speed``
    /// (rad/s) in ``plane`` (``"xy"``, ``"xz"``, ``"yz"``), optionally
    /// starting at ``initial_phase``, turning the other way, or ramping its
    /// speed up from rest over ``ramp`` seconds.
    #[staticmethod]
    #[pyo3(signature = (centre, radius, angular_speed, plane = "xy", *, initial_phase = 0.0, reverse = false, ramp = 0.0))]
    fn circle(
        centre: &Bound<'_, PyAny>,
        radius: f64,
        angular_speed: f64,
        plane: &str,
        initial_phase: f64,
        reverse: bool,
        ramp: f64,
    ) -> PyResult<Self> {
        let c = vector::<3>(centre, "centre")?;
        let mut s = Circle::new(c, radius, angular_speed, self::plane(plane)?)
            .and_then(|s| s.with_initial_phase(initial_phase))
            .and_then(|s| s.with_ramp(ramp))
            .map_err(errors::trajectory)?;
        if reverse {
            s = s.reversed();
        }
        Ok(Self::wrap(
            s,
            format!("circle(centre={:?}, radius={radius:?}, angular_speed={angular_speed:?}, plane={plane:?})", c.as_slice()),
            call(
                "circle",
                vec![v3(&c), Arg::F(radius), Arg::F(angular_speed), Arg::S(plane.into())],
                periodic_kwargs(initial_phase, reverse, ramp),
            ),
        ))
    }

    /// A figure-eight (lemniscate of Gerono family) about ``centre`` with
    /// half-width ``half_width`` along the plane's first axis, half-height
    /// ``half_height`` along the second, one figure every ``period`` s.
    #[staticmethod]
    #[pyo3(signature = (centre, half_width, half_height, period, plane = "xy", *, initial_phase = 0.0, reverse = false, ramp = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn lemniscate(
        centre: &Bound<'_, PyAny>,
        half_width: f64,
        half_height: f64,
        period: f64,
        plane: &str,
        initial_phase: f64,
        reverse: bool,
        ramp: f64,
    ) -> PyResult<Self> {
        let c = vector::<3>(centre, "centre")?;
        let mut s = Lemniscate::new(c, half_width, half_height, period, self::plane(plane)?)
            .and_then(|s| s.with_initial_phase(initial_phase))
            .and_then(|s| s.with_ramp(ramp))
            .map_err(errors::trajectory)?;
        if reverse {
            s = s.reversed();
        }
        Ok(Self::wrap(
            s,
            format!("lemniscate(centre={:?}, half_width={half_width:?}, half_height={half_height:?}, period={period:?}, plane={plane:?})", c.as_slice()),
            call(
                "lemniscate",
                vec![
                    v3(&c),
                    Arg::F(half_width),
                    Arg::F(half_height),
                    Arg::F(period),
                    Arg::S(plane.into()),
                ],
                periodic_kwargs(initial_phase, reverse, ramp),
            ),
        ))
    }

    /// A 360-degree roll from hover at ``start`` back to hover, beginning at
    /// ``start_time`` (s): a ``climb_time`` climb, the ``flip_time`` roll
    /// about the horizontal axis along ``heading`` (rad, also the yaw; 0
    /// rolls about x) with the thrust at ``(1 + beta) g`` when inverted
    /// (``beta`` in (-1, 0]), and a ``climb_time`` brake that stops at the
    /// start altitude, slightly displaced sideways. The specific force turns
    /// once about the axis, so the geometric controller's flatness
    /// feed-forward flies it through the inverted attitude. Position and
    /// velocity of the roll are Gauss-Legendre quadratures of its analytic
    /// acceleration (error below 1e-12 m).
    #[staticmethod]
    #[pyo3(signature = (start, start_time = 0.0, *, flip_time = 1.0, climb_time = 0.5, beta = -0.7, heading = 0.0, gravity = 9.81))]
    fn flip(
        start: &Bound<'_, PyAny>,
        start_time: f64,
        flip_time: f64,
        climb_time: f64,
        beta: f64,
        heading: f64,
        gravity: f64,
    ) -> PyResult<Self> {
        let p = vector::<3>(start, "start")?;
        let shape = FlipShape {
            flip_time,
            climb_time,
            beta,
            heading,
        };
        let f = Flip::new(p, start_time, shape, gravity).map_err(errors::trajectory)?;
        Ok(Self::wrap(
            f,
            format!("flip(start={:?}, start_time={start_time:?}, flip_time={flip_time:?}, climb_time={climb_time:?}, beta={beta:?}, heading={heading:?})", p.as_slice()),
            call(
                "flip",
                vec![v3(&p), Arg::F(start_time)],
                vec![
                    ("flip_time", Arg::F(flip_time)),
                    ("climb_time", Arg::F(climb_time)),
                    ("beta", Arg::F(beta)),
                    ("heading", Arg::F(heading)),
                    ("gravity", Arg::F(gravity)),
                ],
            ),
        ))
    }

    /// Belkheiri et al. section V as published steps: (0.5, 1, 1) m from
    /// t = 0, (0, 0, 1) m from t = 10 s; 20 s.
    #[staticmethod]
    fn belkheiri_steps() -> Self {
        Self::wrap(
            tr::belkheiri_steps::<f64>(),
            "belkheiri_steps()".into(),
            call("belkheiri_steps", vec![], vec![]),
        )
    }

    /// Belkheiri et al. section V through minimum-jerk segments.
    #[staticmethod]
    fn belkheiri_smooth() -> Self {
        Self::wrap(
            tr::belkheiri_smooth::<f64>(),
            "belkheiri_smooth()".into(),
            call("belkheiri_smooth", vec![], vec![]),
        )
    }

    /// Beniak and Gudzenko eq. 22-24 (vertical circle). ``smooth=True``
    /// blends the published velocity jumps (lift-off ramp ``lift_off`` s,
    /// transition half-width ``transition`` s).
    #[staticmethod]
    #[pyo3(signature = (smooth = false, *, lift_off = 0.2, transition = 0.5))]
    fn beniak_circle(smooth: bool, lift_off: f64, transition: f64) -> PyResult<Self> {
        beniak(BeniakShape::Circle, smooth, lift_off, transition)
    }

    /// Beniak and Gudzenko eq. 22, 23, 25 (vertical figure-eight); see
    /// :meth:`beniak_circle`.
    #[staticmethod]
    #[pyo3(signature = (smooth = false, *, lift_off = 0.2, transition = 0.5))]
    fn beniak_eight(smooth: bool, lift_off: f64, transition: f64) -> PyResult<Self> {
        beniak(BeniakShape::Eight, smooth, lift_off, transition)
    }

    /// One lap of the Beniak trajectories ends here (t_s + 5 s).
    #[staticmethod]
    fn beniak_lap_end() -> f64 {
        Beniak::<f64>::lap_end()
    }

    /// The reference at time ``t`` (s).
    fn sample(&self, t: f64) -> PyResult<Reference> {
        let r = guarded(|| self.inner.sample(t).map_err(errors::trajectory))?;
        Ok(Reference { inner: r })
    }

    /// Samples at many times in one call: a dict of arrays ``position``,
    /// ``velocity``, ``acceleration``, ``jerk``, ``snap`` (n, 3) and ``yaw``,
    /// ``yaw_rate``, ``yaw_acceleration`` (n,).
    fn sample_many<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let (shape, ts) = array_any(times, "times")?;
            if shape.len() != 1 {
                return Err(value_error(format!(
                    "times must be one-dimensional, got shape {shape:?}"
                )));
            }
            let tr = self.inner.clone();
            let rs = py
                .detach(|| sample_all(&tr, &ts))
                .map_err(errors::trajectory)?;
            let n = rs.len();
            let d = PyDict::new(py);
            let three = |f: fn(&RRef<f64>) -> Vector3<f64>| {
                let mut v = Vec::with_capacity(3 * n);
                for r in &rs {
                    v.extend_from_slice(f(r).as_slice());
                }
                rows_out(py, n, 3, &v)
            };
            d.set_item("time", vec1_out(py, ts.clone()))?;
            d.set_item("position", three(|r| r.position))?;
            d.set_item("velocity", three(|r| r.velocity))?;
            d.set_item("acceleration", three(|r| r.acceleration))?;
            d.set_item("jerk", three(|r| r.jerk))?;
            d.set_item("snap", three(|r| r.snap))?;
            d.set_item("yaw", vec1_out(py, rs.iter().map(|r| r.yaw).collect()))?;
            d.set_item(
                "yaw_rate",
                vec1_out(py, rs.iter().map(|r| r.yaw_rate).collect()),
            )?;
            d.set_item(
                "yaw_acceleration",
                vec1_out(py, rs.iter().map(|r| r.yaw_acceleration).collect()),
            )?;
            Ok(d)
        })
    }

    /// Time (s) from which the reference is at rest, or None if it moves
    /// forever.
    #[getter]
    fn duration(&self) -> Option<f64> {
        self.inner.duration()
    }

    /// A short name (``"circle"``, ``"step schedule"``, ...).
    #[getter]
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn __repr__(&self) -> String {
        format!("Trajectory.{}", self.desc)
    }

    /// Pickles as the constructor call that made it (or the shipped
    /// scenario it came from): the copy samples the same bits.
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, pyo3::types::PyTuple>)> {
        let restore = py
            .import("quadctl._quadctl")?
            .getattr("_trajectory_restore")?;
        let kwargs = PyDict::new(py);
        let (kind, args) = match &self.recipe {
            Recipe::Call(ctor, args, kw) => {
                for (k, v) in kw {
                    kwargs.set_item(k, v.object(py)?)?;
                }
                let a: Vec<Bound<'py, PyAny>> =
                    args.iter().map(|a| a.object(py)).collect::<PyResult<_>>()?;
                (*ctor, pyo3::types::PyTuple::new(py, a)?)
            }
            Recipe::Builtin(name) => ("scenario", pyo3::types::PyTuple::new(py, [name])?),
        };
        let t = pyo3::types::PyTuple::new(
            py,
            [
                kind.into_pyobject(py)?.into_any(),
                args.into_any(),
                kwargs.into_any(),
            ],
        )?;
        Ok((restore, t))
    }
}

fn beniak(
    shape: BeniakShape,
    smooth: bool,
    lift_off: f64,
    transition: f64,
) -> PyResult<Trajectory> {
    let which = match shape {
        BeniakShape::Circle => "beniak_circle",
        BeniakShape::Eight => "beniak_eight",
    };
    let t = if smooth {
        Beniak::smoothed(
            shape,
            BeniakSmoothing {
                lift_off,
                transition,
            },
        )
        .map_err(errors::trajectory)?
    } else {
        Beniak::published(shape)
    };
    Ok(Trajectory::wrap(
        t,
        format!("{which}(smooth={})", if smooth { "True" } else { "False" }),
        call(
            which,
            vec![Arg::B(smooth)],
            vec![
                ("lift_off", Arg::F(lift_off)),
                ("transition", Arg::F(transition)),
            ],
        ),
    ))
}
