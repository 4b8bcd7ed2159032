//! The Python class `VecPlant` over the fleet of the parent module:
//! argument checks, reset, and the GIL-free step over threads.

use super::*;

/// N quadrotor plants stepped together in Rust: the engine of
/// ``quadctl.gym`` (use :class:`quadctl.gym.QuadEnv` and
/// :class:`quadctl.gym.QuadVectorEnv`, which document tasks, actions,
/// observations, rewards and termination).
///
/// ``step(actions)`` takes actions of shape ``(n, 4)`` in ``[-1, 1]``
/// (clipped) and returns ``(obs (n, 13), reward (n,), terminated (n,),
/// truncated (n,), reason (n,) uint8 codes into ``REASONS``)``, stepping
/// every vehicle in one call without the GIL, on ``threads`` threads (0:
/// one per core). A vehicle whose episode ended is reset by its next
/// step (the action ignored, reward 0): Gymnasium's next-step autoreset.
///
/// ``observation="estimate"`` observes each vehicle through its sensors
/// (``sensors="mocap"`` or ``"gps"``; default the scenario's estimation,
/// else mocap) and quad-sim's error-state EKF, stepped in the same call.
#[pyclass(module = "quadctl")]
pub struct VecPlant {
    cfg: Config,
    vehicles: Vec<Vehicle>,
    /// The vehicles' lane groups, `LANES` vehicles each.
    groups: Vec<Group>,
    /// What the last step gave per vehicle (kept: a fresh buffer per step
    /// cost its page faults).
    outs: Vec<Out>,
    seed: u64,
    threads: usize,
}

fn spread(d: Option<&Bound<'_, PyDict>>, key: &str, default: f64, max: f64) -> PyResult<f64> {
    let v = match d.map(|d| d.get_item(key)).transpose()?.flatten() {
        Some(x) => x.extract::<f64>().map_err(|_| {
            crate::convert::type_error(format!("dispersion[{key:?}] must be a number"))
        })?,
        None => default,
    };
    if v.is_finite() && (0.0..=max).contains(&v) {
        Ok(v)
    } else {
        Err(errors::control(ControlError::Parameter {
            name: match key {
                "motor" => "dispersion.motor",
                "latency" => "dispersion.latency",
                "position" => "start.position",
                "velocity" => "start.velocity",
                "tilt" => "start.tilt",
                "yaw" => "start.yaw",
                "rates" => "start.rates",
                _ => "dispersion",
            },
            value: v,
        }))
    }
}

fn check_keys(d: Option<&Bound<'_, PyDict>>, what: &str, keys: &[&str]) -> PyResult<()> {
    if let Some(d) = d {
        for k in d.keys() {
            let k: String = k.extract().unwrap_or_default();
            if !keys.contains(&k.as_str()) {
                return Err(value_error(format!(
                    "{what} has no entry {k:?} (known: {})",
                    keys.join(", ")
                )));
            }
        }
    }
    Ok(())
}

/// The sensors and filter of `observation` (`sensors` a suite name, or
/// the scenario's, else mocap), and whether [`SHORT_HISTORY`] covers their
/// latency.
fn estimation_arg(
    observation: Observation,
    sensors: Option<&str>,
    base: &RScenario,
) -> PyResult<Option<(Estimation, bool)>> {
    if observation == Observation::State {
        return match sensors {
            None => Ok(None),
            Some(_) => Err(value_error(
                "sensors applies to observation=\"estimate\" only",
            )),
        };
    }
    let e = match (sensors, &base.estimation) {
        (Some(name), _) => Estimation::named("ekf", name).map_err(|_| {
            value_error(format!(
                "sensors must be \"mocap\" or \"gps\", got {name:?}"
            ))
        })?,
        (None, Some(e)) => e.clone(),
        (None, None) => Estimation::new(quad_sim::sensors::SensorSuite::mocap()),
    };
    if e.validate_with_history(base.plant_rate, SHORT_HISTORY)
        .is_ok()
    {
        return Ok(Some((e, true)));
    }
    e.validate(base.plant_rate)
        .map_err(|err| value_error(format!("sensors: {err}")))?;
    Ok(Some((e, false)))
}

fn positive(name: &'static str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(errors::control(ControlError::Parameter { name, value: v }))
    }
}

impl VecPlant {
    /// Episode 0 of every vehicle from `seed`, or, without one, each
    /// vehicle's next episode.
    fn reset_all(&mut self, seed: Option<u64>) -> PyResult<Vec<Out>> {
        if let Some(s) = seed {
            self.seed = s;
        }
        let s = self.seed;
        let cfg = &self.cfg;
        let vs: Result<Vec<Vehicle>, SimError> = self
            .vehicles
            .iter()
            .enumerate()
            .map(|(i, v)| cfg.vehicle(s, i, if seed.is_some() { 0 } else { v.episode + 1 }))
            .collect();
        self.vehicles = vs.map_err(errors::sim)?;
        Ok(self.vehicles.iter().map(|v| cfg.reset_out(v)).collect())
    }
}

#[pymethods]
impl VecPlant {
    #[classattr]
    const OBSERVATION_SIZE: usize = OBS;

    #[new]
    #[pyo3(signature = (num_envs, *, task = "hover", action = "ctbr", observation = "state", sensors = None, scenario = None, control_rate = 100.0, episode_duration = None, dispersion = None, start = None, max_rates = None, threads = 0, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: i64,
        task: &str,
        action: &str,
        observation: &str,
        sensors: Option<&str>,
        scenario: Option<&Bound<'_, PyAny>>,
        control_rate: f64,
        episode_duration: Option<f64>,
        dispersion: Option<&Bound<'_, PyDict>>,
        start: Option<&Bound<'_, PyDict>>,
        max_rates: Option<&Bound<'_, PyAny>>,
        threads: usize,
        seed: u64,
    ) -> PyResult<Self> {
        guarded(|| {
            if num_envs < 1 {
                return Err(value_error(format!(
                    "num_envs must be at least 1, got {num_envs}"
                )));
            }
            let task = Task::from_name(task)?;
            let action = Action::from_name(action)?;
            let observation = Observation::from_name(observation)?;
            let base = match scenario {
                None => quad_sim::catalog::scenario(match task {
                    Task::Track => "beniak-circle",
                    _ => "hover-recovery",
                })
                .map_err(errors::sim)?,
                Some(s) => crate::sweep::scenario_arg(s)?,
            };
            let estimation = estimation_arg(observation, sensors, &base)?;
            let control_rate = positive("control_rate", control_rate)?;
            let timing = base.validate(control_rate).map_err(|e| match e {
                SimError::InvalidScenario { .. } => value_error(format!(
                    "control_rate {control_rate} Hz must divide the scenario's plant rate {} Hz ({e})",
                    base.plant_rate
                )),
                e => errors::sim(e),
            })?;
            let duration = match episode_duration {
                Some(d) => positive("episode_duration", d)?,
                None => base.duration,
            };
            let max_steps = (duration / timing.h).round().max(1.0) as u64;
            check_keys(
                start,
                "start",
                &["position", "velocity", "tilt", "yaw", "rates"],
            )?;
            // Unlike a sweep's, the gym's plant is nominal unless asked.
            let nominal = Dispersion {
                mass: 0.0,
                inertia: 0.0,
                drag: 0.0,
                wind: 0.0,
            };
            let d = crate::sweep::dispersion_arg(dispersion, nominal, &["motor", "latency"])?;
            let motor = spread(dispersion, "motor", 0.0, 0.9)?;
            let latency = spread(dispersion, "latency", 0.0, 0.5)?;
            let (pos_default, tilt_default) = match task {
                Task::Hover => (Vector3::new(1.0, 1.0, 0.5), 0.5),
                _ => (Vector3::new(0.1, 0.1, 0.1), 0.1),
            };
            let position = match start.map(|d| d.get_item("position")).transpose()?.flatten() {
                None => pos_default,
                Some(p) => {
                    let v = crate::convert::vector::<3>(&p, "start[\"position\"]")?;
                    for c in v.iter() {
                        if !(c.is_finite() && *c >= 0.0) {
                            return Err(errors::control(ControlError::Parameter {
                                name: "start.position",
                                value: *c,
                            }));
                        }
                    }
                    v
                }
            };
            let st = Start {
                position,
                velocity: spread(
                    start,
                    "velocity",
                    if task == Task::Hover { 1.0 } else { 0.1 },
                    100.0,
                )?,
                tilt: spread(start, "tilt", tilt_default, 1.5)?,
                yaw: spread(
                    start,
                    "yaw",
                    if task == Task::Hover {
                        std::f64::consts::PI
                    } else {
                        0.1
                    },
                    10.0,
                )?,
                rates: spread(
                    start,
                    "rates",
                    if task == Task::Hover { 1.0 } else { 0.1 },
                    100.0,
                )?,
            };
            let max_rates = crate::convert::vector_or::<3>(
                max_rates,
                "max_rates",
                Vector3::new(6.0, 6.0, 3.0),
            )?;
            for (i, r) in max_rates.iter().enumerate() {
                positive(["max_rates.x", "max_rates.y", "max_rates.z"][i], *r)?;
            }
            let (_, base_command_delay) = base.latency.steps(timing.h).map_err(errors::sim)?;
            let cfg = Config {
                task,
                action,
                substeps: (timing.h.recip() / control_rate).round().max(1.0) as u64,
                h: timing.h,
                max_steps,
                dispersion: d,
                motor,
                latency_steps: (latency / timing.h).round() as u64,
                start: st,
                max_rates,
                box_half: Vector3::new(2.0, 2.0, 0.5),
                segment: duration / (MIN_JERK_POINTS - 1) as f64,
                base_command_delay,
                estimation,
                base,
            };
            // Asked once: on Linux the answer reads the cgroup files, which
            // costs more than stepping a few vehicles.
            let threads = match threads {
                0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
                t => t,
            };
            let mut p = Self {
                cfg,
                vehicles: Vec::new(),
                groups: (0..(num_envs as usize).div_ceil(LANES))
                    .map(|_| Group::new())
                    .collect(),
                outs: Vec::new(),
                seed,
                threads,
            };
            let cfg = &p.cfg;
            p.vehicles = (0..num_envs as usize)
                .map(|i| cfg.vehicle(seed, i, 0))
                .collect::<Result<_, _>>()
                .map_err(errors::sim)?;
            Ok(p)
        })
    }

    /// Number of vehicles.
    #[getter]
    fn num_envs(&self) -> usize {
        self.vehicles.len()
    }

    /// ``"state"`` or ``"estimate"``: what the observation is made of.
    #[getter]
    fn observation(&self) -> &'static str {
        match self.cfg.estimation {
            None => "state",
            Some(_) => "estimate",
        }
    }

    /// Bytes a vehicle holds, on average over the fleet: its struct, its
    /// share of its lane group (the packed airframes, rate loops and
    /// allocators) and, observing the estimate, its estimator (the filter
    /// with its history, the sensor queues), the allocator's own overhead
    /// not counted.
    #[getter]
    fn bytes_per_vehicle(&self) -> usize {
        let n = self.vehicles.len().max(1);
        let groups = self.groups.len() * std::mem::size_of::<Group>();
        let total: usize = self
            .vehicles
            .iter()
            .map(|v| {
                std::mem::size_of::<Vehicle>() + v.filter.as_ref().map_or(0, Filter::footprint)
            })
            .sum();
        (total + groups) / n
    }

    /// Plant steps per environment step.
    #[getter]
    fn substeps(&self) -> u64 {
        self.cfg.substeps
    }

    /// Environment step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.cfg.substeps as f64 * self.cfg.h
    }

    /// Environment steps of a full episode (then it is truncated).
    #[getter]
    fn max_episode_steps(&self) -> u64 {
        self.cfg.max_steps.div_ceil(self.cfg.substeps)
    }

    /// The reason names the codes of ``step`` index.
    #[classattr]
    fn reasons() -> Vec<&'static str> {
        REASONS.to_vec()
    }

    /// The reward of the step that terminates an episode.
    #[classattr]
    fn termination_penalty() -> f64 {
        TERMINATION_PENALTY
    }

    /// Starts episode 0 of every vehicle from ``seed``, or without one
    /// each vehicle's next episode; returns the observations (n, 13).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        let outs = guarded(|| self.reset_all(seed))?;
        let mut obs = Vec::with_capacity(outs.len() * OBS);
        for o in &outs {
            obs.extend_from_slice(&o.obs);
        }
        Ok(rows_out(py, outs.len(), OBS, &obs).into_any())
    }

    /// One environment step of every vehicle (see the class).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<u8>>,
    )> {
        let n = self.vehicles.len();
        let (shape, flat) = array_any(actions, "actions")?;
        let ok = match shape.as_slice() {
            [k, 4] => *k == n,
            [4] => n == 1,
            _ => false,
        };
        if !ok {
            return Err(value_error(format!(
                "actions must have shape ({n}, 4), got {shape:?}"
            )));
        }
        let mut acts: Vec<[f64; 4]> = Vec::with_capacity(n);
        for (i, c) in flat.chunks_exact(4).enumerate() {
            if !c.iter().all(|x| x.is_finite()) {
                return Err(value_error(format!(
                    "actions must be finite: row {i} is {c:?}"
                )));
            }
            acts.push([
                c[0].clamp(-1.0, 1.0),
                c[1].clamp(-1.0, 1.0),
                c[2].clamp(-1.0, 1.0),
                c[3].clamp(-1.0, 1.0),
            ]);
        }
        let seed = self.seed;
        let threads = self.threads;
        // Below a few hundred vehicles a thread costs more than it saves.
        let threads = threads.clamp(1, n.div_ceil(256).max(1));
        let cfg = &self.cfg;
        let vehicles = &mut self.vehicles;
        let groups = &mut self.groups;
        // Every vehicle's entry is written by the step (its reset or its
        // step's end).
        self.outs.resize(n, Out::default());
        let outs = &mut self.outs;
        guarded(|| {
            py.detach(|| {
                let run = |first: usize, gs: &mut [Group], vs: &mut [Vehicle], os: &mut [Out]| {
                    let chunks = vs.chunks_mut(LANES).zip(os.chunks_mut(LANES));
                    for (j, (g, (v, o))) in gs.iter_mut().zip(chunks).enumerate() {
                        let i = first + j * LANES;
                        cfg.step_lanes(g, seed, i, v, &acts[i..i + v.len()], o);
                    }
                };
                if threads <= 1 {
                    run(0, groups, vehicles, outs);
                } else {
                    // Blocks of lane groups handed out as threads free up
                    // (the calling thread works too): a thread slowed by
                    // other load on the machine then does fewer blocks
                    // instead of holding back the step. Which thread steps
                    // a vehicle changes none of its numbers.
                    const BLOCK: usize = 16 * LANES;
                    let blocks = groups
                        .chunks_mut(BLOCK / LANES)
                        .zip(vehicles.chunks_mut(BLOCK).zip(outs.chunks_mut(BLOCK)))
                        .enumerate()
                        .map(|(b, (gs, (vs, os)))| (b * BLOCK, gs, vs, os));
                    let queue = std::sync::Mutex::new(blocks);
                    let work = || loop {
                        let next = match queue.lock() {
                            Ok(mut q) => q.next(),
                            Err(_) => None,
                        };
                        match next {
                            Some((first, gs, vs, os)) => run(first, gs, vs, os),
                            None => break,
                        }
                    };
                    std::thread::scope(|s| {
                        for _ in 1..threads {
                            s.spawn(work);
                        }
                        work();
                    });
                }
            });
            Ok(())
        })?;
        let outs = self.outs.as_slice();
        let mut obs = Vec::with_capacity(n * OBS);
        for o in outs {
            obs.extend_from_slice(&o.obs);
        }
        let reward: Vec<f64> = outs.iter().map(|o| o.reward).collect();
        let term: Vec<bool> = outs.iter().map(|o| o.terminated).collect();
        let trunc: Vec<bool> = outs.iter().map(|o| o.truncated).collect();
        let reason: Vec<u8> = outs.iter().map(|o| o.reason).collect();
        Ok((
            rows_out(py, n, OBS, &obs).into_any(),
            vec1_out(py, reward),
            PyArray1::from_vec(py, term),
            PyArray1::from_vec(py, trunc),
            PyArray1::from_vec(py, reason),
        ))
    }

    /// The true rigid-body states (n, 13): ``[x, y, z, vx, vy, vz, qw, qx,
    /// qy, qz, p, q, r]``.
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let mut d = Vec::with_capacity(self.vehicles.len() * 13);
        for v in &self.vehicles {
            let q = v.x.attitude.quaternion();
            d.extend_from_slice(v.x.position.as_slice());
            d.extend_from_slice(v.x.velocity.as_slice());
            d.extend_from_slice(&[q.w, q.i, q.j, q.k]);
            d.extend_from_slice(v.x.rates.as_slice());
        }
        rows_out(py, self.vehicles.len(), 13, &d).into_any()
    }

    /// The rotor speeds (n, 4), rad/s.
    fn rotor_speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let d: Vec<f64> = self
            .vehicles
            .iter()
            .flat_map(|v| v.w.iter().copied())
            .collect();
        rows_out(py, self.vehicles.len(), 4, &d).into_any()
    }

    /// Each vehicle's time in its episode (n,), s.
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let h = self.cfg.h;
        vec1_out(py, self.vehicles.iter().map(|v| v.k as f64 * h).collect())
    }

    /// Each vehicle's plant mass as drawn (n,), kg.
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec1_out(py, self.vehicles.iter().map(|v| v.plant.mass()).collect())
    }

    /// Each vehicle's episode counter (n,), from 0 at ``reset``.
    fn episodes(&self) -> Vec<u64> {
        self.vehicles.iter().map(|v| v.episode).collect()
    }

    /// Each vehicle's command delay (n,), plant steps.
    fn command_delays(&self) -> Vec<usize> {
        self.vehicles.iter().map(|v| v.delay.delay()).collect()
    }
}
