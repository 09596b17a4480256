//! The PyO3 bindings: module `herd._herd` (feature `python`, enabled by maturin).
//!
//! Everything here converts between numpy arrays and the plain-Rust core and maps
//! [`EnvError`] onto Python exceptions (`ValueError` for bad actions, options and reward
//! inputs, `herd.HerdError` for the rest, always with herd's message). Environment steps run
//! with the GIL released. PyO3 turns a Rust panic into a Python exception, and the core
//! checks its inputs so that none is expected.

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

use herd_core::{ActionSpace, Episode, GoalObs};
use herd_record::DemoMeta;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::{EnvError, EnvOptions, HerdEnv, VecCore, VecStep, demos};

create_exception!(
    _herd,
    HerdError,
    PyException,
    "A herd file, configuration or simulator error; the message names the file and field."
);

fn to_py(err: EnvError) -> PyErr {
    match err {
        EnvError::Action { .. } | EnvError::Config { .. } | EnvError::Reward { .. } => {
            PyValueError::new_err(err.to_string())
        }
        other => {
            // Keep the whole chain of causes in the message.
            let mut message = other.to_string();
            let mut source = std::error::Error::source(&other);
            while let Some(cause) = source {
                let text = cause.to_string();
                if !message.contains(&text) {
                    message.push_str(": ");
                    message.push_str(&text);
                }
                source = cause.source();
            }
            HerdError::new_err(message)
        }
    }
}

fn lock<T>(mutex: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    mutex
        .lock()
        .map_err(|_| HerdError::new_err("herd environment poisoned by an earlier failure"))
}

fn options(
    task: String,
    n_blocks: Option<usize>,
    n: Option<usize>,
    urdf: Option<PathBuf>,
    seed: u64,
) -> EnvOptions {
    EnvOptions {
        task,
        n_blocks,
        n,
        urdf,
        seed,
    }
}

fn contiguous<'a>(array: &'a PyReadonlyArray1<'_, f32>, what: &str) -> PyResult<&'a [f32]> {
    array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected a contiguous float32 array")))
}

type ObsArrays<'py> = (
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
);

fn obs_arrays(py: Python<'_>, obs: GoalObs) -> ObsArrays<'_> {
    (
        PyArray1::from_vec(py, obs.observation),
        PyArray1::from_vec(py, obs.achieved_goal),
        PyArray1::from_vec(py, obs.desired_goal),
    )
}

/// One herd environment (the Gymnasium class in `herd.envs` wraps it).
#[pyclass(module = "herd._herd")]
struct RawEnv {
    env: Mutex<HerdEnv>,
    name: String,
    observation_dim: usize,
    goal_dim: usize,
    action: ActionSpace,
    max_episode_steps: usize,
    can_render: bool,
}

#[pymethods]
impl RawEnv {
    #[new]
    #[pyo3(signature = (task, n_blocks=None, n=None, urdf=None, seed=0))]
    fn new(
        py: Python<'_>,
        task: String,
        n_blocks: Option<usize>,
        n: Option<usize>,
        urdf: Option<PathBuf>,
        seed: u64,
    ) -> PyResult<Self> {
        let options = options(task, n_blocks, n, urdf, seed);
        let env = py.detach(|| HerdEnv::new(&options)).map_err(to_py)?;
        let spec = env.spec().clone();
        Ok(RawEnv {
            can_render: env.can_render(),
            env: Mutex::new(env),
            name: spec.name,
            observation_dim: spec.observation_dim,
            goal_dim: spec.goal_dim,
            action: spec.action,
            max_episode_steps: spec.max_episode_steps,
        })
    }

    #[getter]
    fn name(&self) -> &str {
        &self.name
    }
    #[getter]
    fn observation_dim(&self) -> usize {
        self.observation_dim
    }
    #[getter]
    fn goal_dim(&self) -> usize {
        self.goal_dim
    }
    /// Length of the action vector (1 for a discrete action).
    #[getter]
    fn action_dim(&self) -> usize {
        self.action.slice_len()
    }
    /// Number of discrete actions, or None for a continuous space.
    #[getter]
    fn discrete_n(&self) -> Option<usize> {
        match self.action {
            ActionSpace::Discrete { n } => Some(n),
            ActionSpace::Continuous { .. } => None,
        }
    }
    /// Bound of a continuous action, or None for a discrete space.
    #[getter]
    fn max_u(&self) -> Option<f32> {
        match self.action {
            ActionSpace::Continuous { max_u, .. } => Some(max_u),
            ActionSpace::Discrete { .. } => None,
        }
    }
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.max_episode_steps
    }
    #[getter]
    fn can_render(&self) -> bool {
        self.can_render
    }

    /// `(observation, achieved_goal, desired_goal)` of a new episode.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<ObsArrays<'py>> {
        let obs = py.detach(|| lock(&self.env).map(|mut env| env.reset(seed)))?;
        Ok(obs_arrays(py, obs))
    }

    /// `(observation, achieved_goal, desired_goal, reward, terminated, truncated, is_success)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<f32>>,
        f64,
        bool,
        bool,
        bool,
    )> {
        let action = contiguous(&action, "action")?.to_vec();
        let step = py
            .detach(|| lock(&self.env).map(|mut env| env.step(&action)))?
            .map_err(to_py)?;
        let (o, ag, dg) = obs_arrays(py, step.obs);
        Ok((
            o,
            ag,
            dg,
            f64::from(step.reward),
            step.terminated,
            step.truncated,
            step.info.is_success,
        ))
    }

    /// Rewards of `(rows, goal_dim)` achieved and desired goals, as `(rows,)` float32.
    fn compute_reward<'py>(
        &self,
        py: Python<'py>,
        achieved: PyReadonlyArray2<'py, f32>,
        desired: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (a, d) = (achieved.as_slice(), desired.as_slice());
        let (Ok(a), Ok(d)) = (a, d) else {
            return Err(PyValueError::new_err(
                "compute_reward: expected contiguous float32 arrays",
            ));
        };
        let rewards = lock(&self.env)?.compute_reward(a, d).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, rewards))
    }

    /// Whether one achieved goal is a success for one desired goal.
    fn is_success(
        &self,
        achieved: PyReadonlyArray1<'_, f32>,
        desired: PyReadonlyArray1<'_, f32>,
    ) -> PyResult<bool> {
        let (a, d) = (
            contiguous(&achieved, "achieved_goal")?,
            contiguous(&desired, "desired_goal")?,
        );
        lock(&self.env)?
            .is_success(a, d)
            .ok_or_else(|| PyValueError::new_err("is_success: goals of the wrong length"))
    }

    /// An `(height, width, 3)` uint8 frame of the current state.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (h, w, rgb) = py
            .detach(|| lock(&self.env).map(|env| env.render_rgb()))?
            .map_err(to_py)?;
        Ok(PyArray1::from_vec(py, rgb).reshape([h, w, 3])?.into_any())
    }
}

/// N herd environments stepped on Rust threads (the Gymnasium vector class in
/// `herd.vector` wraps it).
#[pyclass(module = "herd._herd")]
struct RawVecEnv {
    core: Mutex<VecCore>,
    n: usize,
    dims: (usize, usize, usize),
}

type VecArrays<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

impl RawVecEnv {
    fn arrays<'py>(&self, py: Python<'py>, step: VecStep) -> PyResult<VecArrays<'py>> {
        let (o, g, _) = self.dims;
        let n = self.n;
        Ok((
            PyArray1::from_vec(py, step.observation)
                .reshape([n, o])?
                .into_any(),
            PyArray1::from_vec(py, step.achieved_goal)
                .reshape([n, g])?
                .into_any(),
            PyArray1::from_vec(py, step.desired_goal)
                .reshape([n, g])?
                .into_any(),
            PyArray1::from_vec(py, step.reward),
            PyArray1::from_vec(py, step.terminated),
            PyArray1::from_vec(py, step.truncated),
            PyArray1::from_vec(py, step.is_success),
            PyArray1::from_vec(py, step.reset),
        ))
    }
}

#[pymethods]
impl RawVecEnv {
    #[new]
    #[pyo3(signature = (task, num_envs, threads, n_blocks=None, n=None, urdf=None, seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        task: String,
        num_envs: usize,
        threads: usize,
        n_blocks: Option<usize>,
        n: Option<usize>,
        urdf: Option<PathBuf>,
        seed: u64,
    ) -> PyResult<Self> {
        let options = options(task, n_blocks, n, urdf, seed);
        let core = py
            .detach(|| VecCore::new(&options, num_envs, threads))
            .map_err(to_py)?;
        let spec = core.env(0).spec();
        let dims = (spec.observation_dim, spec.goal_dim, spec.action.slice_len());
        Ok(RawVecEnv {
            n: core.len(),
            core: Mutex::new(core),
            dims,
        })
    }

    /// `(obs, achieved_goal, desired_goal, reward, terminated, truncated, is_success, reset)`
    /// of every environment after a reset (environment `i` seeded with `seed + i`).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<VecArrays<'py>> {
        let step = py.detach(|| lock(&self.core).map(|mut core| core.reset(seed)))?;
        self.arrays(py, step)
    }

    /// Steps with `(num_envs, action_dim)` float32 actions; the same eight arrays.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<VecArrays<'py>> {
        let actions = actions
            .as_slice()
            .map_err(|_| PyValueError::new_err("actions: expected a contiguous float32 array"))?
            .to_vec();
        let step = py
            .detach(|| lock(&self.core).map(|mut core| core.step(&actions)))?
            .map_err(to_py)?;
        self.arrays(py, step)
    }
}

fn meta_dict<'py>(py: Python<'py>, meta: &DemoMeta) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("kind", meta.kind.as_str())?;
    dict.set_item("task", &meta.task)?;
    dict.set_item("robot", &meta.robot)?;
    dict.set_item("robot_sha256", &meta.robot_sha256)?;
    dict.set_item("action_mode", &meta.action_mode)?;
    dict.set_item("seed", meta.seed)?;
    dict.set_item("observation_dim", meta.observation_dim)?;
    dict.set_item("goal_dim", meta.goal_dim)?;
    dict.set_item("action_dim", meta.action_dim)?;
    dict.set_item("step_duration_ns", meta.step_duration_ns)?;
    dict.set_item("env_config", &meta.env_config)?;
    let generator = PyDict::new(py);
    for (k, v) in &meta.generator {
        generator.set_item(k, v)?;
    }
    dict.set_item("generator", generator)?;
    Ok(dict)
}

fn episode_dict<'py>(
    py: Python<'py>,
    episode: &Episode,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let t = episode.len();
    let (o, g, a) = (
        episode.observation_dim,
        episode.goal_dim,
        episode.action_dim,
    );
    let matrix = |values: &[f32], rows: usize, cols: usize| -> PyResult<Bound<'py, PyAny>> {
        Ok(PyArray1::from_slice(py, values)
            .reshape([rows, cols])?
            .into_any())
    };
    let dict = PyDict::new(py);
    dict.set_item("obs", matrix(&episode.observations, t + 1, o)?)?;
    dict.set_item("achieved_goal", matrix(&episode.achieved_goals, t + 1, g)?)?;
    dict.set_item("desired_goal", matrix(&episode.desired_goals, t, g)?)?;
    dict.set_item("acs", matrix(&episode.actions, t, a)?)?;
    dict.set_item("rewards", PyArray1::from_slice(py, &episode.rewards))?;
    dict.set_item("is_success", PyArray1::from_slice(py, &episode.is_success))?;
    dict.set_item("terminated", PyArray1::from_slice(py, &episode.terminated))?;
    dict.set_item("truncated", episode.truncated)?;
    dict.set_item("is_demo", episode.is_demo)?;
    dict.set_item("seed", seed)?;
    Ok(dict)
}

fn demos_result<'py>(
    py: Python<'py>,
    meta: &DemoMeta,
    episodes: &[Episode],
    seeds: &[Option<u64>],
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyList>)> {
    let list = PyList::empty(py);
    for (i, episode) in episodes.iter().enumerate() {
        list.append(episode_dict(py, episode, seeds.get(i).copied().flatten())?)?;
    }
    Ok((meta_dict(py, meta)?, list))
}

/// `(meta, episodes)` of a herd MCAP demo or recording file.
#[pyfunction]
fn load_demos<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyList>)> {
    let file = py.detach(|| demos::load(&path)).map_err(to_py)?;
    demos_result(py, &file.meta, &file.episodes, &file.seeds)
}

/// `(meta, episodes)` of a reference `.npz` file, checked against `task`.
#[pyfunction]
#[pyo3(signature = (path, task, n_blocks=None, urdf=None))]
fn from_reference_npz<'py>(
    py: Python<'py>,
    path: PathBuf,
    task: String,
    n_blocks: Option<usize>,
    urdf: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyList>)> {
    let options = options(task, n_blocks, None, urdf, 0);
    let (meta, episodes) = py
        .detach(|| demos::from_reference_npz(&path, &options))
        .map_err(to_py)?;
    demos_result(py, &meta, &episodes, &[])
}

fn item<'py>(dict: &Bound<'py, PyDict>, key: &str, e: usize) -> PyResult<Bound<'py, PyAny>> {
    dict.get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("episode {e}: missing key `{key}`")))
}

fn floats(value: &Bound<'_, PyAny>, key: &str, e: usize) -> PyResult<Vec<f32>> {
    let array = value.cast::<numpy::PyArrayDyn<f32>>().map_err(|_| {
        PyValueError::new_err(format!("episode {e}: `{key}` is not a float32 array"))
    })?;
    Ok(array.readonly().as_array().iter().copied().collect())
}

fn flags(value: &Bound<'_, PyAny>, key: &str, e: usize) -> PyResult<Vec<bool>> {
    let array = value
        .cast::<numpy::PyArrayDyn<bool>>()
        .map_err(|_| PyValueError::new_err(format!("episode {e}: `{key}` is not a bool array")))?;
    Ok(array.readonly().as_array().iter().copied().collect())
}

fn width(value: &Bound<'_, PyAny>, key: &str, e: usize) -> PyResult<usize> {
    let array = value
        .cast::<numpy::PyUntypedArray>()
        .map_err(|_| PyValueError::new_err(format!("episode {e}: `{key}` is not an array")))?;
    match array.shape() {
        [_, w] => Ok(*w),
        other => Err(PyValueError::new_err(format!(
            "episode {e}: `{key}` has shape {other:?}, expected (rows, width)"
        ))),
    }
}

/// Writes episodes (dicts of float32 / bool arrays, as `load_demos` returns them) to an
/// MCAP demo file for `task`.
#[pyfunction]
#[pyo3(signature = (path, task, episodes, n_blocks=None, n=None, urdf=None, env_config=None, overwrite=false))]
#[allow(clippy::too_many_arguments)]
fn save_demos(
    py: Python<'_>,
    path: PathBuf,
    task: String,
    episodes: Vec<Bound<'_, PyDict>>,
    n_blocks: Option<usize>,
    n: Option<usize>,
    urdf: Option<PathBuf>,
    env_config: Option<String>,
    overwrite: bool,
) -> PyResult<(u64, u64, u64)> {
    let options = options(task, n_blocks, n, urdf, 0);
    let mut converted = Vec::with_capacity(episodes.len());
    let mut seeds = Vec::with_capacity(episodes.len());
    for (e, dict) in episodes.iter().enumerate() {
        let obs = item(dict, "obs", e)?;
        let ag = item(dict, "achieved_goal", e)?;
        let acs = item(dict, "acs", e)?;
        converted.push(Episode {
            observation_dim: width(&obs, "obs", e)?,
            goal_dim: width(&ag, "achieved_goal", e)?,
            action_dim: width(&acs, "acs", e)?,
            observations: floats(&obs, "obs", e)?,
            achieved_goals: floats(&ag, "achieved_goal", e)?,
            desired_goals: floats(&item(dict, "desired_goal", e)?, "desired_goal", e)?,
            actions: floats(&acs, "acs", e)?,
            rewards: floats(&item(dict, "rewards", e)?, "rewards", e)?,
            is_success: flags(&item(dict, "is_success", e)?, "is_success", e)?,
            terminated: flags(&item(dict, "terminated", e)?, "terminated", e)?,
            truncated: item(dict, "truncated", e)?.extract()?,
            is_demo: true,
        });
        seeds.push(match dict.get_item("seed")? {
            Some(seed) if !seed.is_none() => Some(seed.extract::<u64>()?),
            _ => None,
        });
    }
    let seeds: Option<Vec<u64>> = seeds.iter().copied().collect();
    let report = py
        .detach(|| {
            demos::save(
                &path,
                &options,
                &converted,
                seeds.as_deref(),
                env_config.as_deref(),
                overwrite,
            )
        })
        .map_err(to_py)?;
    Ok((report.episodes, report.steps, report.bytes))
}

/// The URDF text of the robot the arm tasks use unless given `urdf=` (bundled with herd-sim).
#[pyfunction]
fn bundled_urdf() -> &'static str {
    herd_sim::PANDA_URDF
}

#[pymodule]
#[pyo3(name = "_herd")]
fn herd_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<RawEnv>()?;
    m.add_class::<RawVecEnv>()?;
    m.add_function(wrap_pyfunction!(load_demos, m)?)?;
    m.add_function(wrap_pyfunction!(save_demos, m)?)?;
    m.add_function(wrap_pyfunction!(from_reference_npz, m)?)?;
    m.add_function(wrap_pyfunction!(bundled_urdf, m)?)?;
    m.add("HerdError", m.py().get_type::<HerdError>())?;
    Ok(())
}
