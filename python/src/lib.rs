//! `flexkane._flexkane`: the compiled part of the `flexkane` Python package (PyO3, abi3).
//!
//! Pinocchio-shaped: a [`PyModel`] built once by `load`, a [`PyData`] workspace, free functions
//! on `(model, data, ...)` that take and return NumPy arrays, `simulate` (the CLI's run), and a
//! [`PySimulator`] that advances a state under held torques or runs a controller at a rate. The
//! time stepping goes through [`engine`] only. The interpreter lock is released while the
//! library integrates (`simulate`, `Simulator.advance_to`, `Simulator.track` between ticks).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use flexkane::io::{load_robot, LoadError as RustLoadError, LoadOptions};
use flexkane::kane::{self, Data, Motors};
use flexkane::sim::scenario::Runner;
use flexkane::sim::{actuated_coordinate, ControlRate, Scenario, ScenarioError};
use flexkane::study::api::{self, Overrides, SimulateError};
use flexkane::study::track::{thresholds_exceeded, Thresholds, TrackPlan};
use flexkane::Model;
use flexkane_integrators::{IntegratorConfig, Method, Stats, Tolerance};
use nalgebra::{DVector, Vector3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub mod engine;

static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// One diagnostic for Python: (file, line, column, element, message, severity).
type DiagnosticTuple = (String, Option<usize>, Option<usize>, String, String, String);
/// Natural modes for Python: (frequencies \[Hz\], shapes nq × modes).
type Modes<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);
/// A run for Python: (columns, values, summary JSON, files written).
type SimulateOutput<'py> = (Vec<String>, Bound<'py, PyArray2<f64>>, String, Vec<String>);
/// Tracked rows for Python: (columns, values, summary dict).
type TrackOutput<'py> = (Vec<String>, Bound<'py, PyArray2<f64>>, Bound<'py, PyDict>);

/// An instance of one of the package's Python exception classes (`flexkane._errors`), made by
/// `make` from the class.
fn raise<'py>(
    py: Python<'py>,
    class: &str,
    make: impl FnOnce(&Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>>,
) -> PyErr {
    let made = py
        .import("flexkane._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| make(&c));
    match made {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// The `LoadError` of a robot that did not load: the CLI's diagnostics, every problem.
fn load_error(py: Python<'_>, e: &RustLoadError) -> PyErr {
    let mut lines: Vec<String> = e.diagnostics.iter().map(|d| d.to_string()).collect();
    let n = e.errors().count();
    lines.push(format!(
        "{n} error{}: the robot was not loaded",
        if n == 1 { "" } else { "s" }
    ));
    let diags: Vec<DiagnosticTuple> = e
        .diagnostics
        .iter()
        .map(|d| {
            (
                d.file.display().to_string(),
                d.line,
                d.column,
                d.element.clone(),
                d.message.clone(),
                d.severity.to_string(),
            )
        })
        .collect();
    raise(py, "LoadError", |c| c.call1((lines.join("\n"), diags)))
}

/// A robot model (immutable): coordinates, joints, links. Built by `flexkane.load`.
#[pyclass(name = "Model", module = "flexkane", frozen)]
pub struct PyModel {
    model: Arc<Model>,
    id: u64,
    actuated: Vec<usize>,
    joint_coords: Vec<usize>,
    joint_names: Vec<String>,
}

impl PyModel {
    fn new(model: Model) -> Self {
        let mut actuated = Vec::new();
        let mut joint_coords = Vec::new();
        let mut joint_names = Vec::new();
        for (body, j) in model.joints() {
            let Some(c) = model.bodies[body].joint_coord else {
                continue;
            };
            joint_names.push(j.name.clone());
            joint_coords.push(c);
            actuated.push(actuated_coordinate(&model, &j.name).unwrap_or(c));
        }
        PyModel {
            model: Arc::new(model),
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            actuated,
            joint_coords,
            joint_names,
        }
    }

    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Generalized forces (length dof) from per-joint values: an array (one per moving joint,
    /// `joints` order) or a dict {joint: value}; `None` is zero.
    fn joint_forces(&self, tau: Option<&Bound<'_, PyAny>>) -> PyResult<DVector<f64>> {
        let mut out = DVector::zeros(self.dof());
        let Some(tau) = tau else {
            return Ok(out);
        };
        if tau.is_none() {
            return Ok(out);
        }
        if let Ok(d) = tau.downcast::<PyDict>() {
            for (k, v) in d.iter() {
                let name: String = k.extract()?;
                let x: f64 = v.extract()?;
                let j = self
                    .joint_names
                    .iter()
                    .position(|n| *n == name)
                    .ok_or_else(|| {
                        PyKeyError::new_err(format!(
                            "tau: \"{name}\" is not a moving joint; joints are: {}",
                            self.joint_names.join(", ")
                        ))
                    })?;
                out[self.actuated[j]] += x;
            }
            return Ok(out);
        }
        let mut per_joint = DVector::zeros(self.actuated.len());
        read_vector(tau, "tau (one per joint)", &mut per_joint)?;
        for (j, &c) in self.actuated.iter().enumerate() {
            out[c] += per_joint[j];
        }
        Ok(out)
    }

    /// A state vector from an array (length dof) or a dict {coordinate: value} (unnamed = 0;
    /// a flexible joint's name alone sets its motor coordinate too, as in scenario files).
    fn state_vector(&self, x: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<DVector<f64>> {
        let mut out = DVector::zeros(self.dof());
        let Some(x) = x else {
            return Ok(out);
        };
        if x.is_none() {
            return Ok(out);
        }
        if let Ok(d) = x.downcast::<PyDict>() {
            let mut map = std::collections::BTreeMap::new();
            for (k, v) in d.iter() {
                map.insert(k.extract::<String>()?, v.extract::<f64>()?);
            }
            let named = flexkane::state::NamedState {
                q: map,
                v: Default::default(),
            };
            let (q, _) = named
                .to_vectors(&self.model, what)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            return Ok(q);
        }
        read_vector(x, what, &mut out)?;
        Ok(out)
    }
}

/// Copy a 1-D float array (or anything `numpy.asarray` takes) into `out`, checking its length.
fn read_vector(obj: &Bound<'_, PyAny>, what: &str, out: &mut DVector<f64>) -> PyResult<()> {
    let arr: PyReadonlyArray1<'_, f64> = match obj.extract() {
        Ok(a) => a,
        Err(_) => {
            let np = obj.py().import("numpy")?;
            np.call_method1("ascontiguousarray", (obj, "float64"))
                .and_then(|a| a.extract())
                .map_err(|_| {
                    PyTypeError::new_err(format!(
                        "{what}: expected a 1-D array of floats of length {}",
                        out.len()
                    ))
                })?
        }
    };
    let a = arr.as_array();
    if a.len() != out.len() {
        return Err(PyValueError::new_err(format!(
            "{what} has length {}, expected {}",
            a.len(),
            out.len()
        )));
    }
    for (o, x) in out.iter_mut().zip(a.iter()) {
        *o = *x;
    }
    Ok(())
}

fn array1<'py>(py: Python<'py>, v: &DVector<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

#[pymethods]
impl PyModel {
    /// Robot name (URDF `<robot name>`).
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    /// Names of the generalized coordinates, in the CLI's order (motor coordinates of flexible
    /// joints, joint coordinates, modal coordinates).
    #[getter]
    fn coordinates(&self) -> Vec<String> {
        self.model.coordinates.names.clone()
    }

    /// Number of generalized coordinates (= number of generalized speeds).
    #[getter]
    fn nq(&self) -> usize {
        self.dof()
    }

    /// Number of generalized speeds (= `nq`).
    #[getter]
    fn nv(&self) -> usize {
        self.dof()
    }

    /// Names of the moving joints in tree order (the order of per-joint torques).
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.joint_names.clone()
    }

    /// Names of the links that carry a body frame, in tree order (links merged through fixed
    /// joints are named by their body's link).
    #[getter]
    fn links(&self) -> Vec<String> {
        self.model.bodies.iter().map(|b| b.name.clone()).collect()
    }

    /// Names of the flexible links (those with tip deflections), in tree order.
    #[getter]
    fn flexible_links(&self) -> Vec<String> {
        self.model
            .flexible_bodies()
            .map(|(_, b)| b.name.clone())
            .collect()
    }

    /// Per joint (`joints` order): the coordinate index its actuator acts on (the motor
    /// coordinate of a flexible joint, else the joint coordinate).
    #[getter]
    fn actuated(&self) -> Vec<usize> {
        self.actuated.clone()
    }

    /// Per joint (`joints` order): the index of its link-side joint coordinate θ.
    #[getter]
    fn joint_coordinates(&self) -> Vec<usize> {
        self.joint_coords.clone()
    }

    /// Gravity in the world frame [m/s²].
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.model.gravity.as_slice())
    }

    /// Index of a coordinate by name (KeyError when unknown).
    fn index(&self, name: &str) -> PyResult<usize> {
        self.model
            .coordinates
            .index(name)
            .ok_or_else(|| PyKeyError::new_err(format!("no coordinate \"{name}\"")))
    }

    /// Generalized forces (length nq) [N·m or N] from per-joint torques: an array (one per
    /// joint, `joints` order) or a dict {joint: value}; a flexible joint's torque acts on its
    /// motor coordinate (motor torque × gear ratio), as the CLI's `--tau`.
    fn generalized_forces<'py>(
        &self,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, &self.joint_forces(Some(tau))?))
    }

    /// A coordinate vector (length nq) from a dict {name: value} [rad, m] (unnamed = 0; a
    /// flexible joint's name alone sets its motor coordinate too).
    fn vector<'py>(
        &self,
        py: Python<'py>,
        values: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(
            py,
            &self.state_vector(Some(values.as_any()), "vector")?,
        ))
    }

    /// A new workspace for the algorithms on this model.
    fn create_data(&self) -> PyData {
        PyData::new(self)
    }

    /// The same robot with other gravity [m/s²] (x, y, z in the world frame).
    fn with_gravity(&self, gravity: [f64; 3]) -> PyModel {
        let mut m = (*self.model).clone();
        m.gravity = Vector3::from(gravity);
        PyModel::new(m)
    }

    /// The rigid counterpart: same geometry and inertias, every joint and link rigid (rotor
    /// inertia kept as armature).
    fn rigid_counterpart(&self) -> PyModel {
        PyModel::new(self.model.rigid_counterpart())
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, nq={}, joints={}, flexible links={})",
            self.model.name,
            self.dof(),
            self.joint_names.len(),
            self.model.flexible_bodies().count()
        )
    }
}

/// The workspace of the algorithms (one per model and thread): no allocation per evaluation
/// inside the library.
#[pyclass(name = "Data", module = "flexkane")]
pub struct PyData {
    data: Data,
    model_id: u64,
    q: DVector<f64>,
    v: DVector<f64>,
    u: DVector<f64>,
}

impl PyData {
    fn new(m: &PyModel) -> Self {
        let n = m.dof();
        PyData {
            data: Data::new(&m.model),
            model_id: m.id,
            q: DVector::zeros(n),
            v: DVector::zeros(n),
            u: DVector::zeros(n),
        }
    }

    fn check(&self, m: &PyModel) -> PyResult<()> {
        if self.model_id != m.id {
            return Err(PyValueError::new_err(
                "this Data was created by another Model: use model.create_data()",
            ));
        }
        Ok(())
    }
}

fn dyn_error(e: kane::DynamicsError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Forward dynamics: the accelerations ẍ (length nq) [rad/s², m/s²] solving M(q)·ẍ = τ − c − k
/// at coordinates `q` [rad, m], rates `v` and generalized forces `tau` (length nq; build it
/// from per-joint torques with `model.generalized_forces`).
#[pyfunction]
fn forward_dynamics<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    data.check(model)?;
    let d = &mut *data;
    read_vector(q, "q", &mut d.q)?;
    read_vector(v, "v", &mut d.v)?;
    read_vector(tau, "tau", &mut d.u)?;
    let a =
        kane::forward_dynamics(&model.model, &mut d.data, &d.q, &d.v, &d.u).map_err(dyn_error)?;
    Ok(array1(py, a))
}

/// Inverse dynamics: the generalized forces τ = M·a + c + k (length nq) [N·m, N] that produce
/// accelerations `a` at (q, v). Entries on unactuated coordinates (link-side angles of flexible
/// joints, modes) are the residual forces `a` would need there.
#[pyfunction]
fn inverse_dynamics<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    a: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    data.check(model)?;
    let d = &mut *data;
    read_vector(q, "q", &mut d.q)?;
    read_vector(v, "v", &mut d.v)?;
    read_vector(a, "a", &mut d.u)?;
    let t =
        kane::inverse_dynamics(&model.model, &mut d.data, &d.q, &d.v, &d.u).map_err(dyn_error)?;
    Ok(array1(py, t))
}

/// The mass matrix M(q) (nq × nq, symmetric positive definite) [kg·m², kg·m, kg].
#[pyfunction]
fn mass_matrix<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    data.check(model)?;
    let d = &mut *data;
    read_vector(q, "q", &mut d.q)?;
    let m = kane::mass_matrix(&model.model, &mut d.data, &d.q).map_err(dyn_error)?;
    let n = m.nrows();
    let rows = Array2::from_shape_fn((n, n), |(i, j)| m[(i, j)]);
    Ok(rows.into_pyarray(py))
}

/// The mechanical energy at (q, v) [J]: a dict with `kinetic`, `gravity`, `bending`,
/// `joint_springs` and `total`.
#[pyfunction]
fn energy<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    data.check(model)?;
    let d = &mut *data;
    read_vector(q, "q", &mut d.q)?;
    read_vector(v, "v", &mut d.v)?;
    let e = kane::energy(&model.model, &mut d.data, &d.q, &d.v).map_err(dyn_error)?;
    let out = PyDict::new(py);
    out.set_item("kinetic", e.kinetic)?;
    out.set_item("gravity", e.gravity)?;
    out.set_item("bending", e.bending)?;
    out.set_item("joint_springs", e.joint_springs)?;
    out.set_item("total", e.total)?;
    Ok(out)
}

/// Elastic tip deflection of every flexible link at coordinates `q`: a dict {link: array
/// [y, z]} of the tip displacement in the beam frame [m] (the `tip.<link>.y|z` columns).
#[pyfunction]
fn tip_deflections<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    data.check(model)?;
    let d = &mut *data;
    read_vector(q, "q", &mut d.q)?;
    let out = PyDict::new(py);
    for t in kane::tip_deflections(&model.model, &d.q).map_err(dyn_error)? {
        let name = &model.model.bodies[t.body].name;
        let yz = [t.displacement_beam.y, t.displacement_beam.z];
        out.set_item(name, PyArray1::from_slice(py, &yz))?;
    }
    Ok(out)
}

/// Linearized natural modes about a configuration at rest `q` (default: zero), gravity's
/// stiffness included: `(frequencies_hz, shapes)` with `shapes[:, k]` the shape of mode `k` over
/// all nq coordinates (largest entry 1; held coordinates 0). `motors`: "locked" (brakes; the
/// CLI's default) or "free" (rigid-body modes at 0 Hz).
#[pyfunction]
#[pyo3(signature = (model, q=None, motors="locked"))]
fn natural_modes<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: Option<&Bound<'py, PyAny>>,
    motors: &str,
) -> PyResult<Modes<'py>> {
    let motors = match motors {
        "locked" => Motors::Locked,
        "free" => Motors::Free,
        other => {
            return Err(PyValueError::new_err(format!(
                "motors: expected \"locked\" or \"free\", got \"{other}\""
            )))
        }
    };
    let q = model.state_vector(q, "q")?;
    let mut data = Data::new(&model.model);
    let modes = kane::natural_modes(&model.model, &mut data, &q, motors).map_err(dyn_error)?;
    let freqs: Vec<f64> = modes.iter().map(|m| m.frequency_hz).collect();
    let n = model.dof();
    let shapes = Array2::from_shape_fn((n, modes.len()), |(i, k)| modes[k].shape[i]);
    Ok((PyArray1::from_vec(py, freqs), shapes.into_pyarray(py)))
}

/// Load a URDF (inline `<flexibility>` elements allowed) with an optional flexibility YAML
/// overlay; raises `flexkane.LoadError` with every problem (`FILE:LINE:COL: error: ...`).
#[pyfunction]
#[pyo3(signature = (urdf, flex=None, package_paths=Vec::new()))]
fn load(
    py: Python<'_>,
    urdf: PathBuf,
    flex: Option<PathBuf>,
    package_paths: Vec<PathBuf>,
) -> PyResult<PyModel> {
    let opts = LoadOptions {
        flexibility: flex,
        package_paths,
        require_meshes: false,
    };
    let robot = py
        .allow_threads(|| load_robot(&urdf, &opts))
        .map_err(|e| load_error(py, &e))?;
    Ok(PyModel::new(robot.model))
}

fn pairs(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, f64)>> {
    let mut out = Vec::new();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            out.push((k.extract()?, v.extract()?));
        }
    }
    Ok(out)
}

fn method(name: &str) -> PyResult<Method> {
    name.parse::<Method>().map_err(|_| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        PyValueError::new_err(format!(
            "unknown integrator \"{name}\"; the integrators are: {}",
            names.join(", ")
        ))
    })
}

/// The CLI's `simulate` run: returns `(columns, values, summary_json)`; the Python wrapper
/// `flexkane.simulate` builds the `Result` and raises on an early stop.
#[pyfunction]
#[pyo3(signature = (path, t_end=None, integrator=None, rtol=None, atol=None, step=None, dt=None,
    flex=None, motors_locked=false, gravity=None, set=None, tau=None, out=None, plots=true,
    package_paths=Vec::new(), atol_scaled=None))]
#[allow(clippy::too_many_arguments)]
fn _simulate<'py>(
    py: Python<'py>,
    path: PathBuf,
    t_end: Option<f64>,
    integrator: Option<&str>,
    rtol: Option<f64>,
    atol: Option<f64>,
    step: Option<f64>,
    dt: Option<f64>,
    flex: Option<PathBuf>,
    motors_locked: bool,
    gravity: Option<[f64; 3]>,
    set: Option<&Bound<'py, PyDict>>,
    tau: Option<&Bound<'py, PyDict>>,
    out: Option<PathBuf>,
    plots: bool,
    package_paths: Vec<PathBuf>,
    atol_scaled: Option<f64>,
) -> PyResult<SimulateOutput<'py>> {
    if atol.is_some() && atol_scaled.is_some() {
        return Err(PyValueError::new_err(
            "give atol (one value for every component) or atol_scaled (a fraction of each \
             component's scale), not both",
        ));
    }
    let o = Overrides {
        flex,
        package_paths,
        t_end,
        integrator: integrator.map(method).transpose()?,
        rtol,
        atol,
        atol_scaled,
        step,
        dt,
        set: pairs(set)?,
        tau: pairs(tau)?,
        motors_locked,
        gravity,
        out,
        no_plots: !plots,
    };
    let run = py.allow_threads(|| api::simulate(&path, &o, None));
    let run = match run {
        Ok(r) => r,
        Err(SimulateError::Job(flexkane::study::job::JobError::Load(e))) => {
            return Err(load_error(py, &e))
        }
        Err(SimulateError::Scenario(e)) => {
            return Err(raise(py, "LoadError", |c| c.call1((e.to_string(),))))
        }
        Err(e) => return Err(PyValueError::new_err(e.to_string())),
    };
    let nc = run.columns.len();
    let values = Array2::from_shape_vec((run.rows(), nc), run.values)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let files = run.files.iter().map(|f| f.display().to_string()).collect();
    Ok((
        run.columns,
        values.into_pyarray(py),
        run.summary.to_string(),
        files,
    ))
}

/// A Rust PD law on the actuated coordinates: `tau_j = kp_j·(target_j − q[a_j]) − kd_j·v[a_j]`
/// (per joint, `model.actuated` indices), run without the interpreter lock; the baseline of
/// the controller-overhead bench and a fast default.
#[pyclass(name = "PD", module = "flexkane", frozen)]
#[derive(Clone)]
pub struct PyPd {
    kp: Vec<f64>,
    kd: Vec<f64>,
    target: Vec<f64>,
}

#[pymethods]
impl PyPd {
    /// Gains `kp` [N·m/rad], `kd` [N·m·s/rad] and `target` [rad], one per joint.
    #[new]
    fn py_new(kp: Vec<f64>, kd: Vec<f64>, target: Vec<f64>) -> PyResult<Self> {
        if kp.len() != kd.len() || kp.len() != target.len() {
            return Err(PyValueError::new_err(
                "kp, kd and target must have one entry per joint",
            ));
        }
        Ok(PyPd { kp, kd, target })
    }
}

struct PdLaw {
    pd: PyPd,
    actuated: Vec<usize>,
}

impl engine::JointLaw for PdLaw {
    fn name(&self) -> &str {
        "PD"
    }
    fn compute(
        &mut self,
        _t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        out: &mut [f64],
    ) -> Result<(), String> {
        for (j, &c) in self.actuated.iter().enumerate() {
            out[j] = self.pd.kp[j] * (self.pd.target[j] - q[c]) - self.pd.kd[j] * v[c];
        }
        Ok(())
    }
}

/// A Python callable `controller(t, q, v) -> tau` (per joint), called with the lock held.
struct PyLaw {
    f: Py<PyAny>,
    error: Option<PyErr>,
    n_joints: usize,
    /// Wall time spent in the calls (taking the lock, arrays in and out, the callable) \[s\].
    time: f64,
    calls: usize,
}

impl engine::JointLaw for PyLaw {
    fn name(&self) -> &str {
        "python"
    }
    fn compute(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        out: &mut [f64],
    ) -> Result<(), String> {
        let n = self.n_joints;
        let start = std::time::Instant::now();
        let r: PyResult<()> = Python::with_gil(|py| {
            let qa = PyArray1::from_slice(py, q.as_slice());
            let va = PyArray1::from_slice(py, v.as_slice());
            let tau = self.f.bind(py).call1((t, qa, va))?;
            let mut buf = DVector::zeros(n);
            read_vector(&tau, "controller output (one torque per joint)", &mut buf)?;
            out[..n].copy_from_slice(buf.as_slice());
            Ok(())
        });
        self.time += start.elapsed().as_secs_f64();
        self.calls += 1;
        r.map_err(|e| {
            let msg = e.to_string();
            self.error.get_or_insert(e);
            msg
        })
    }
}

/// Integrator counters as a dict.
fn stats_dict<'py>(py: Python<'py>, s: &Stats, ticks: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("accepted_steps", s.accepted_steps)?;
    d.set_item("rejected_steps", s.rejected_steps)?;
    d.set_item("f_evals", s.f_evals)?;
    d.set_item("jacobian_evals", s.jacobian_evals)?;
    d.set_item("factorizations", s.factorizations)?;
    d.set_item("newton_iterations", s.newton_iterations)?;
    d.set_item("mass_evals", s.mass_evals)?;
    d.set_item("newton_failures", s.newton_failures)?;
    d.set_item("residual_evals", s.residual_evals)?;
    d.set_item("ticks", ticks)?;
    Ok(d)
}

/// A simulation of one model under held torques or a controller at a rate.
#[pyclass(name = "Simulator", module = "flexkane", subclass)]
pub struct PySimulator {
    /// The model it runs (the gravity override applied), with its joint tables.
    model: PyModel,
    config: IntegratorConfig,
    motors_locked: bool,
    state: engine::State,
    /// The integrator session of `advance_to`, kept across calls until `reset` or `track`. (A
    /// `Mutex` only because a Python class must be `Sync`: every method that uses it takes
    /// `&mut self`, so it is reached through `get_mut`, never locked.)
    session: Mutex<Option<engine::Session>>,
}

impl PySimulator {
    fn stop_error(
        &self,
        py: Python<'_>,
        stop: &engine::Stop,
        partial: PyObject,
        cause: Option<PyErr>,
    ) -> PyErr {
        let reason = PyDict::new(py);
        let _ = reason.set_item("kind", stop.kind);
        let _ = reason.set_item("message", &stop.message);
        let msg = format!(
            "the simulation stopped at t = {} s: {}: {}",
            self.state.t, stop.kind, stop.message
        );
        let err = raise(py, "SimulationError", |c| c.call1((msg, reason, partial)));
        if let Some(c) = cause {
            err.set_cause(py, Some(c));
        }
        err
    }

    fn state_tuple(&self, py: Python<'_>) -> PyResult<PyObject> {
        let d = PyDict::new(py);
        d.set_item("t", self.state.t)?;
        d.set_item("q", array1(py, &self.state.q))?;
        d.set_item("v", array1(py, &self.state.v))?;
        Ok(d.into_any().unbind())
    }

    /// The `advance_to` session (`&mut self`: never contended).
    fn session(&mut self) -> &mut Option<engine::Session> {
        self.session
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Back to t = 0 at (q, v), zero counters, no session (the next `advance_to` starts one).
    fn restart_at(&mut self, q: DVector<f64>, v: DVector<f64>) {
        self.state.q = q;
        self.state.v = v;
        self.state.t = 0.0;
        self.state.stats = Stats::default();
        self.state.ticks = 0;
        *self.session() = None;
    }
}

/// A tracking scenario read for `Simulator.track`: its plan on the simulator's model and the
/// values it supplies.
struct ScenarioRun {
    plan: TrackPlan,
    duration: f64,
    dt: f64,
    rate: Option<ControlRate>,
    thresholds: Option<Thresholds>,
}

/// Reads `path` for a simulator of `model`: the blocks `flexkane track` runs, the same robot
/// (coordinates) and gravity.
fn scenario_run(py: Python<'_>, path: &Path, model: &Model) -> PyResult<ScenarioRun> {
    let scenario_error = |e: ScenarioError| raise(py, "LoadError", |c| c.call1((e.to_string(),)));
    let s = Scenario::from_file(path).map_err(scenario_error)?;
    s.check_blocks(path, Runner::Track)
        .map_err(scenario_error)?;
    let opts = LoadOptions {
        flexibility: s.flexibility.clone(),
        package_paths: s.package_paths.clone(),
        require_meshes: false,
    };
    let robot = py
        .allow_threads(|| load_robot(&s.robot, &opts))
        .map_err(|e| load_error(py, &e))?;
    let (ours, theirs) = (&model.coordinates.names, &robot.model.coordinates.names);
    if ours != theirs {
        return Err(PyValueError::new_err(format!(
            "{}: the scenario's robot {} has the coordinates [{}], this Simulator's model has \
             [{}]: make the Simulator from that robot (flexkane.load)",
            path.display(),
            s.robot.display(),
            theirs.join(", "),
            ours.join(", ")
        )));
    }
    if let Some(g) = s.gravity {
        if Vector3::from(g) != model.gravity {
            return Err(PyValueError::new_err(format!(
                "{}: gravity: the scenario's {g:?} m/s² is not this Simulator's {:?}: make the \
                 Simulator with gravity={g:?}",
                path.display(),
                model.gravity.as_slice()
            )));
        }
    }
    let plan = TrackPlan::new(&s, model)
        .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    Ok(ScenarioRun {
        rate: plan.rate,
        plan,
        duration: s.duration,
        dt: s.output.dt,
        thresholds: s.thresholds,
    })
}

#[pymethods]
impl PySimulator {
    /// A simulator at t = 0, q = 0, v = 0. `integrator`: a name of `flexkane integrators`;
    /// `rtol`, `atol`: tolerances (default: a scenario's, rtol 1e-2 for radau5 and 1e-3 for the
    /// other methods, and an absolute tolerance of 1e-3 of each component's characteristic
    /// magnitude, `Model::state_scale`; a number sets one atol for every component); `step`:
    /// fixed step [s] (adaptive methods then run at a constant step); `gravity` [m/s²]
    /// overrides the model's; `motors_locked` holds the motors.
    #[new]
    #[pyo3(signature = (model, integrator="radau5", rtol=None, atol=None, step=None,
        gravity=None, motors_locked=false))]
    fn py_new(
        model: &PyModel,
        integrator: &str,
        rtol: Option<f64>,
        atol: Option<f64>,
        step: Option<f64>,
        gravity: Option<[f64; 3]>,
        motors_locked: bool,
    ) -> PyResult<Self> {
        let mut config = flexkane::sim::scenario::default_integrator_for(method(integrator)?);
        if let Some(r) = rtol {
            config.common.rtol = r;
        }
        if let Some(a) = atol {
            config.common.atol = Tolerance::Scalar(a);
        }
        if let Some(h) = step {
            config.common.initial_step = Some(h);
            if config.method.is_adaptive() {
                config.common.fixed_step = true;
            }
        }
        config
            .validate()
            .map_err(|e| PyValueError::new_err(format!("integrator settings: {e}")))?;
        let m = match gravity {
            Some(g) => {
                let mut m = (*model.model).clone();
                m.gravity = Vector3::from(g);
                Arc::new(m)
            }
            None => Arc::clone(&model.model),
        };
        let n = m.dof();
        Ok(PySimulator {
            model: PyModel {
                model: m,
                id: model.id,
                actuated: model.actuated.clone(),
                joint_coords: model.joint_coords.clone(),
                joint_names: model.joint_names.clone(),
            },
            config,
            motors_locked,
            state: engine::State {
                t: 0.0,
                q: DVector::zeros(n),
                v: DVector::zeros(n),
                stats: Stats::default(),
                ticks: 0,
            },
            session: Mutex::new(None),
        })
    }

    /// Back to t = 0 at `q`, `v` (arrays of length nq or dicts {coordinate: value}; default 0),
    /// counters at zero; the next `advance_to` starts a new integrator session.
    #[pyo3(signature = (q=None, v=None))]
    fn reset(
        &mut self,
        q: Option<&Bound<'_, PyAny>>,
        v: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let q = self.model.state_vector(q, "q")?;
        let v = self.model.state_vector(v, "v")?;
        self.restart_at(q, v);
        Ok(())
    }

    /// Current time [s].
    #[getter]
    fn t(&self) -> f64 {
        self.state.t
    }

    /// Current coordinates (a copy, length nq) [rad, m].
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.state.q)
    }

    /// Current rates (a copy, length nq) [rad/s, m/s].
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.state.v)
    }

    /// Integrator counters since the last reset (and control ticks).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        stats_dict(py, &self.state.stats, self.state.ticks)
    }

    /// Advance to time `t` [s] with `tau` held over the interval: one torque per joint
    /// (`model.joints` order; a flexible joint's acts on its motor, as the CLI's `--tau`) as an
    /// array or a dict {joint: value}; `None` is zero. One integrator session runs across the
    /// calls (step size, Jacobian and factorization kept); a `tau` that differs from the last
    /// call's is a step of the held input, told to the integrator as a control tick. The
    /// interpreter lock is released while integrating. Raises `SimulationError` (with the state
    /// reached) when the run fails.
    #[pyo3(signature = (t, tau=None))]
    fn advance_to(
        &mut self,
        py: Python<'_>,
        t: f64,
        tau: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        if !(t.is_finite() && t >= self.state.t) {
            return Err(PyValueError::new_err(format!(
                "advance_to: t = {t} must be finite and not before the current time {}",
                self.state.t
            )));
        }
        let forces = self.model.joint_forces(tau)?;
        let setup = engine::Setup {
            model: &self.model.model,
            config: &self.config,
            motors_locked: self.motors_locked,
        };
        let state = &mut self.state;
        let session = self
            .session
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner);
        let stop = py
            .allow_threads(|| engine::advance(&setup, state, session, t, &forces))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        if !stop.completed() {
            let partial = self.state_tuple(py)?;
            return Err(self.stop_error(py, &stop, partial, None));
        }
        Ok(())
    }

    /// Run `controller` every 1/`rate` s [Hz] up to time `t_end` [s] (zero-order hold between
    /// ticks): a Python callable `controller(t, q, v) -> tau` (NumPy arrays in, one torque per
    /// joint out) or a `flexkane.PD`. Rows every `dt` [s] from the current time. With
    /// `scenario` (a tracking scenario file), the simulator first goes back to t = 0 at the
    /// scenario's start, and `t_end`, `rate`, `dt` default to its `duration`,
    /// `controller.rate`, `output.dt` (see the Python wrapper `Simulator.track`). Returns
    /// `(columns, values, summary)`; the Python wrapper makes a `Result`. The lock is released
    /// between ticks.
    #[pyo3(signature = (t_end, controller, rate=None, dt=None, scenario=None))]
    fn _track<'py>(
        &mut self,
        py: Python<'py>,
        t_end: Option<f64>,
        controller: &Bound<'py, PyAny>,
        rate: Option<f64>,
        dt: Option<f64>,
        scenario: Option<PathBuf>,
    ) -> PyResult<TrackOutput<'py>> {
        let run = match &scenario {
            Some(p) => Some(scenario_run(py, p, &self.model.model)?),
            None => None,
        };
        // The tick period [s]: the argument's, the file's (as `flexkane track` computes it), or
        // 1 ms.
        if let Some(hz) = rate.filter(|hz| !(*hz > 0.0 && hz.is_finite())) {
            return Err(PyValueError::new_err(format!(
                "rate must be positive, got {hz}"
            )));
        }
        let period = match (rate, run.as_ref().and_then(|r| r.rate)) {
            (Some(hz), _) => 1.0 / hz,
            (None, Some(ControlRate::Period(p))) => p,
            (None, Some(ControlRate::Continuous)) => {
                return Err(PyValueError::new_err(format!(
                    "{}: controller.rate: not given, so the scenario's controller would run \
                     continuously; a Python controller runs at a rate: give rate=... [Hz] (or \
                     controller.rate in the file)",
                    scenario
                        .as_deref()
                        .unwrap_or(Path::new("scenario"))
                        .display()
                )))
            }
            (None, None) => 1e-3,
        };
        let t_end = match (t_end, &run) {
            (Some(t), _) => t,
            (None, Some(r)) => r.duration,
            (None, None) => {
                return Err(PyTypeError::new_err(
                    "track: give t_end [s] or a scenario file",
                ))
            }
        };
        let start = match &run {
            Some(_) => 0.0,
            None => self.state.t,
        };
        if !(t_end.is_finite() && t_end > start) {
            return Err(PyValueError::new_err(format!(
                "track: t_end = {t_end} must be finite and after the start time {start}"
            )));
        }
        let dt = dt.or(run.as_ref().map(|r| r.dt)).unwrap_or(period);
        let nj = self.model.actuated.len();
        enum Law {
            Rust(PdLaw),
            Python(PyLaw),
        }
        let mut law = if let Ok(pd) = controller.downcast::<PyPd>() {
            let pd = pd.get().clone();
            if pd.kp.len() != nj {
                return Err(PyValueError::new_err(format!(
                    "PD has {} gains, the model has {nj} joints",
                    pd.kp.len()
                )));
            }
            Law::Rust(PdLaw {
                pd,
                actuated: self.model.actuated.clone(),
            })
        } else if controller.is_callable() {
            Law::Python(PyLaw {
                f: controller.clone().unbind(),
                error: None,
                n_joints: nj,
                time: 0.0,
                calls: 0,
            })
        } else {
            return Err(PyTypeError::new_err(
                "controller must be a callable controller(t, q, v) -> tau or a flexkane.PD",
            ));
        };
        // The run's state: the scenario's start, or where the simulator is.
        let (extras, thresholds) = match run {
            Some(r) => {
                self.restart_at(r.plan.q0, r.plan.v0);
                let extras = engine::Extras {
                    reference: r.plan.reference,
                    allocation: r.plan.allocation,
                    disturbance: r.plan.disturbance,
                };
                (extras, r.thresholds)
            }
            None => (engine::Extras::default(), None),
        };
        // The held-torque session does not know of the state this run reaches.
        *self.session() = None;
        let mut rows = Vec::new();
        let lp = engine::Loop {
            law: match &mut law {
                Law::Rust(l) => l,
                Law::Python(l) => l,
            },
            period,
            dt,
            actuated: &self.model.actuated,
            extras,
        };
        let setup = engine::Setup {
            model: &self.model.model,
            config: &self.config,
            motors_locked: self.motors_locked,
        };
        let state = &mut self.state;
        let tracked = py.allow_threads(|| engine::track(&setup, state, t_end, lp, &mut rows));
        let (controller_time, cause) = match &mut law {
            Law::Rust(_) => (None, None),
            Law::Python(l) => (Some((l.time, l.calls)), l.error.take()),
        };
        let tracked = tracked.map_err(|e| PyValueError::new_err(e.to_string()))?;
        let stop = tracked.stop;
        let names = &self.model.model.coordinates.names;
        let mut columns = vec!["t".to_string()];
        columns.extend(names.iter().cloned());
        columns.extend(names.iter().map(|c| format!("{c}_dot")));
        columns.extend(self.model.joint_names.iter().map(|j| format!("tau.{j}")));
        let nc = columns.len();
        let values = Array2::from_shape_vec((rows.len() / nc, nc), rows)
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py);
        let info = stats_dict(py, &self.state.stats, self.state.ticks)?;
        let reason = PyDict::new(py);
        reason.set_item("kind", stop.kind)?;
        reason.set_item("message", &stop.message)?;
        info.set_item("stop", reason)?;
        info.set_item("final_time", self.state.t)?;
        if let Some((time, calls)) = controller_time {
            info.set_item("controller_time", time)?;
            info.set_item("controller_calls", calls)?;
        }
        if let Some(p) = &scenario {
            info.set_item("scenario", p.display().to_string())?;
            info.set_item("rate", rate.unwrap_or(1.0 / period))?;
        }
        if let Some(m) = &tracked.metrics {
            let json = py.import("json")?;
            let to_py = |v: String| json.call_method1("loads", (v,));
            let metrics =
                serde_json::to_string(m).map_err(|e| PyValueError::new_err(e.to_string()))?;
            info.set_item("tracking", to_py(metrics)?)?;
            let exceeded = match &thresholds {
                Some(th) => thresholds_exceeded(m, th),
                None => Vec::new(),
            };
            info.set_item("thresholds_exceeded", exceeded)?;
        }
        if !stop.completed() {
            let partial = (columns.clone(), values.clone(), info.clone())
                .into_pyobject(py)?
                .into_any()
                .unbind();
            return Err(self.stop_error(py, &stop, partial, cause));
        }
        Ok((columns, values, info))
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulator(t={}, nq={}, integrator={})",
            self.state.t,
            self.model.dof(),
            self.config.method.name()
        )
    }
}

/// The compiled module.
#[pymodule]
fn _flexkane(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_class::<PyData>()?;
    m.add_class::<PySimulator>()?;
    m.add_class::<PyPd>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(forward_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(inverse_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(energy, m)?)?;
    m.add_function(wrap_pyfunction!(tip_deflections, m)?)?;
    m.add_function(wrap_pyfunction!(natural_modes, m)?)?;
    m.add_function(wrap_pyfunction!(_simulate, m)?)?;
    Ok(())
}
