//! Stability margins of a sampled state feedback (quad-control's
//! `margins`): `loop_margins`, `hover_margins`, `min_rate` and
//! `scenario_margins`.

use crate::convert::{guarded, matrix, value_error};
use crate::errors;
use crate::model::Params;
use crate::sim::Scenario;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_control::margins::{
    loop_margins as rust_margins, min_rate as rust_min_rate, LoopModel, MarginOptions, Margins,
};
use quad_sim::margins::{linear_margins, CHANNELS};
use quad_sim::Registry;

/// Margins as a dict: ``channels`` (one dict per input: ``gain_margin``,
/// ``gain_reduction_margin``, ``phase_crossover`` rad/s, ``phase_margin``
/// rad, ``crossover`` rad/s, ``delay_margin`` s; None for no crossover),
/// ``delay_margin`` (the smallest, s), ``spectral_radius``, ``rate``.
fn to_dict<'py, const M: usize>(
    py: Python<'py>,
    m: &Margins<f64, M>,
    names: Option<&[&str]>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let mut chans = Vec::new();
    for (i, c) in m.channels.iter().enumerate() {
        let ch = PyDict::new(py);
        if let Some(n) = names {
            ch.set_item("input", n.get(i).copied())?;
        }
        ch.set_item("gain_margin", c.gain_margin)?;
        ch.set_item("gain_reduction_margin", c.gain_reduction_margin)?;
        ch.set_item("phase_crossover", c.phase_crossover)?;
        ch.set_item("phase_margin", c.phase_margin)?;
        ch.set_item("crossover", c.crossover)?;
        ch.set_item("delay_margin", c.delay_margin)?;
        chans.push(ch);
    }
    d.set_item("channels", chans)?;
    d.set_item("delay_margin", m.delay_margin().map(|x| x.1))?;
    d.set_item("spectral_radius", m.spectral_radius)?;
    d.set_item("rate", m.rate)?;
    Ok(d)
}

fn model<const N: usize, const M: usize>(
    a: &Bound<'_, PyAny>,
    b: &Bound<'_, PyAny>,
    tau: Option<f64>,
) -> PyResult<LoopModel<f64, N, M>> {
    let m = LoopModel::new(matrix::<N, N>(a, "A")?, matrix::<N, M>(b, "B")?);
    match tau {
        Some(t) => m.with_time_constant(t).map_err(errors::margins),
        None => Ok(m),
    }
}

/// The shapes `loop_margins` and `min_rate` accept: (states, inputs).
const SHAPES: &str = "(1, 1), (2, 1), (4, 1), (12, 4) or (16, 4)";

/// Dispatches on the shape of ``B`` to the compiled sizes.
macro_rules! by_shape {
    ($b:expr, |$n:ident, $m:ident| $body:expr) => {{
        let shape: Vec<usize> = $b.getattr("shape")?.extract()?;
        match (shape.first().copied(), shape.get(1).copied()) {
            (Some(1), Some(1)) => {
                const $n: usize = 1;
                const $m: usize = 1;
                $body
            }
            (Some(2), Some(1)) => {
                const $n: usize = 2;
                const $m: usize = 1;
                $body
            }
            (Some(4), Some(1)) => {
                const $n: usize = 4;
                const $m: usize = 1;
                $body
            }
            (Some(12), Some(4)) => {
                const $n: usize = 12;
                const $m: usize = 4;
                $body
            }
            (Some(16), Some(4)) => {
                const $n: usize = 16;
                const $m: usize = 4;
                $body
            }
            _ => Err(value_error(format!(
                "B must have shape {SHAPES} (states, inputs), got {shape:?}"
            ))),
        }
    }};
}

/// Gain, phase and delay margins of ``u = -K x`` on ``x' = A x + B u``,
/// sampled at ``rate`` Hz with a zero-order hold, loop at a time at each
/// plant input (the others closed), optionally with a first-order actuator
/// lag of ``motor_time_constant`` s on every input. ``B`` (n, m) with
/// (n, m) one of (1, 1), (2, 1), (4, 1), (12, 4), (16, 4). Raises
/// :class:`MarginError` (``kind``: ``"bad_rate"``, ``"unstable"``...).
///
/// >>> import numpy as np, quadctl
/// >>> m = quadctl.loop_margins([[1.0]], np.array([[1.0]]), [[3.0]], 1e4)
/// >>> round(m["delay_margin"], 3)   # (pi - atan2(sqrt(8), -1)) / sqrt(8)
/// 0.435
#[pyfunction]
#[pyo3(signature = (a, b, k, rate, *, motor_time_constant = None))]
pub fn loop_margins<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    k: &Bound<'py, PyAny>,
    rate: f64,
    motor_time_constant: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let b = numpy_array(py, b)?;
    guarded(|| {
        by_shape!(b, |N, M| {
            let model = model::<N, M>(a, &b, motor_time_constant)?;
            let k = matrix::<M, N>(k, "K")?;
            let m = rust_margins(&model, &k, rate, &MarginOptions::default())
                .map_err(errors::margins)?;
            to_dict(py, &m, None)
        })
    })
}

/// The lowest controller rate, Hz, at which ``u = -K x`` stays stable when
/// sampled (see :func:`loop_margins` for the arguments), scanning down from
/// ``rate``, which must be stable; None if stable at any rate.
///
/// >>> import quadctl, math
/// >>> f = quadctl.min_rate([[1.0]], [[1.0]], [[3.0]], 100.0)
/// >>> abs(f - 1 / math.log(2)) < 1e-9
/// True
#[pyfunction]
#[pyo3(signature = (a, b, k, rate, *, motor_time_constant = None))]
pub fn min_rate<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    k: &Bound<'py, PyAny>,
    rate: f64,
    motor_time_constant: Option<f64>,
) -> PyResult<Option<f64>> {
    let b = numpy_array(py, b)?;
    guarded(|| {
        by_shape!(b, |N, M| {
            let model = model::<N, M>(a, &b, motor_time_constant)?;
            let k = matrix::<M, N>(k, "K")?;
            rust_min_rate(&model, &k, rate).map_err(errors::margins)
        })
    })
}

fn numpy_array<'py>(py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    py.import("numpy")?.call_method1("asarray", (x,))
}

/// The margins of gain ``K`` (4, 12) on the hover loop of ``params`` (its
/// hover linearization with the wrench as input and its rotors' motor lag)
/// at ``rate`` Hz, per wrench channel ``T``, ``tau_x``, ``tau_y``,
/// ``tau_z``, and ``min_rate``.
///
/// >>> import quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> m = quadctl.hover_margins(p, quadctl.Lqr(p).gain, 1000.0)
/// >>> [c["input"] for c in m["channels"]]
/// ['T', 'tau_x', 'tau_y', 'tau_z']
#[pyfunction]
pub fn hover_margins<'py>(
    py: Python<'py>,
    params: &Params,
    k: &Bound<'py, PyAny>,
    rate: f64,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let model = LoopModel::hover(&params.inner).map_err(errors::margins)?;
        let k = matrix::<4, 12>(k, "K")?;
        let m =
            rust_margins(&model, &k, rate, &MarginOptions::default()).map_err(errors::margins)?;
        let d = to_dict(py, &m, Some(&CHANNELS))?;
        d.set_item(
            "min_rate",
            rust_min_rate(&model, &k, rate).map_err(errors::margins)?,
        )?;
        Ok(d)
    })
}

/// The margins of the named linear controller (``"lqr"``, ``"dlqr"``) as
/// the simulator flies it in ``scenario`` (the believed airframe's gain on
/// the plant's hover loop with its motor lag, at the scenario's controller
/// rate), as :func:`hover_margins`; None for a controller that is not a
/// static state feedback.
///
/// >>> import quadctl
/// >>> m = quadctl.scenario_margins(quadctl.Scenario.builtin("wind-gust"), "lqr")
/// >>> m["delay_margin"] > 0.0
/// True
#[pyfunction]
pub fn scenario_margins<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    controller: &str,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    guarded(|| {
        let r = linear_margins(&scenario.inner, controller, &Registry::builtin())
            .map_err(errors::sim)?;
        match r {
            None => Ok(None),
            Some(m) => {
                let d = to_dict(py, &m.margins, Some(&CHANNELS))?;
                d.set_item("min_rate", m.min_rate)?;
                Ok(Some(d))
            }
        }
    })
}
