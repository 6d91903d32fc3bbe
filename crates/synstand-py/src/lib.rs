//! `synstand._core`: PyO3 bindings of synstand-core. Conversions, GIL release and error
//! mapping only; the numerics live in the core crate.

// `!(x > 0.0)` is meant: it also rejects NaN, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyType};
use synstand_core::forward::Engine;
use synstand_core::inverse::{inverse_dynamics, solve_activations};
use synstand_core::model::{Model, ParamValue, TemporalPattern, JOINT_NAMES, MUSCLE_NAMES, SEGMENT_NAMES, SWITCH_PATHS};
use synstand_core::muscle::Vec12;
use synstand_core::outcome::{Outcome, Sample, Tracker, METRIC_NAMES};
use synstand_core::skeletal::{rigid_forward_dynamics, rigid_inverse_dynamics, Chain, Vec2, Vec4};
use synstand_core::{sim, ModelError};

mod sweep;

/// A `synstand.errors.<class>` exception with `msg`. The hierarchy is defined in Python
/// (python/synstand/errors.py: its classes are shown as `synstand.X`, and a missing file is
/// also an OSError, which a class made here could not be); the class is looked up when raised.
pub(crate) fn raise(class: &str, msg: String) -> PyErr {
    Python::attach(|py| {
        let ty = py.import("synstand.errors").and_then(|m| m.getattr(class)).and_then(|t| Ok(t.cast_into::<PyType>()?));
        match ty {
            Ok(ty) => PyErr::from_type(ty, msg),
            Err(e) => e,
        }
    })
}

/// The Python class of each error variant of the core.
fn error_class(e: &ModelError) -> &'static str {
    match e {
        ModelError::OutOfRange { .. } | ModelError::NotFinite { .. } | ModelError::Invalid { .. } | ModelError::UnknownKey { .. } => {
            "ParameterError"
        }
        ModelError::Parse { .. } | ModelError::Io { .. } | ModelError::PathRefused { .. } => "ModelFileError",
        ModelError::NotFound { .. } => "ModelFileNotFoundError",
        ModelError::HashMismatch { .. } => "HashMismatchError",
    }
}

pub(crate) fn err(e: ModelError) -> PyErr {
    raise(error_class(&e), e.to_string())
}

/// Invalid arguments of a binding (shapes, counts): the base class.
pub(crate) fn input_err(msg: String) -> PyErr {
    raise("SynstandError", msg)
}

/// Run a binding's body so that a panic (a bug: every entry point validates its arguments
/// first) reaches Python as a `SynstandError` naming the call, never as a `PanicException`.
pub(crate) fn guard<T>(what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(raise("InternalError", format!("{what}: internal error (a bug in synstand, please report it): {msg}")))
        }
    }
}

/// The values of a 1-D array (any memory layout).
fn values1(a: &PyReadonlyArray1<f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

/// Refuse a non-finite value in `values`, naming the array, the position and the value.
fn all_finite<'a>(name: &str, values: impl IntoIterator<Item = &'a f64>) -> PyResult<()> {
    if let Some((i, v)) = values.into_iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(input_err(format!("{name}: value {i} (flat index) is {v}: every value must be a finite number")));
    }
    Ok(())
}

/// Refuse an empty frame set.
fn non_empty(name: &str, n: usize) -> PyResult<()> {
    if n == 0 {
        return Err(input_err(format!("{name}: 0 frames: at least 1 needed")));
    }
    Ok(())
}

fn vec4(a: &[f64], name: &str) -> PyResult<Vec4> {
    if a.len() != 4 {
        return Err(input_err(format!("{name}: expected 4 values (ankle, knee, hip, trunk), got {}", a.len())));
    }
    if let Some(v) = a.iter().find(|v| !v.is_finite()) {
        return Err(input_err(format!("{name}: {v} is not finite")));
    }
    Ok(Vec4::new(a[0], a[1], a[2], a[3]))
}

/// Rows of a (T, 4) array (or a single (4,) row, given as T = 1).
fn rows4(a: &PyReadonlyArray2<f64>, name: &str) -> PyResult<Vec<Vec4>> {
    let v = a.as_array();
    if v.ncols() != 4 {
        return Err(input_err(format!("{name}: expected shape (T, 4), got {:?}", v.shape())));
    }
    non_empty(name, v.nrows())?;
    v.rows().into_iter().map(|r| vec4(&r.to_vec(), name)).collect()
}

#[pyclass(name = "Model", module = "synstand._core", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyModel {
    pub inner: Model,
}

#[pymethods]
impl PyModel {
    /// The repository's default model (models/default.toml, embedded at build time).
    #[staticmethod]
    fn default() -> PyResult<Self> {
        guard("Model.default", || Ok(PyModel { inner: Model::default() }))
    }

    /// A named variant of the default model (embedded): "reference_impedance", "paper_literal".
    #[staticmethod]
    fn variant(name: &str) -> PyResult<Self> {
        guard("Model.variant", || Model::variant(name).map(|inner| PyModel { inner }).map_err(err))
    }

    /// Load a model file; the files it names must be inside its folder or one of `data_dirs`.
    #[staticmethod]
    #[pyo3(signature = (path, data_dirs = Vec::new()))]
    fn from_toml(path: &str, data_dirs: Vec<String>) -> PyResult<Self> {
        let dirs: Vec<std::path::PathBuf> = data_dirs.into_iter().map(std::path::PathBuf::from).collect();
        guard("Model.from_toml", || {
            Model::from_toml_file_with(std::path::Path::new(path), &dirs).map(|inner| PyModel { inner }).map_err(err)
        })
    }

    /// A copy with parameters changed: {dotted.path: number | bool | str}.
    fn replace(&self, changes: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut batch = Vec::with_capacity(changes.len());
        for (k, v) in changes.iter() {
            let key: String = k.extract().map_err(|_| input_err(format!("parameter names must be strings, got {k}")))?;
            // numpy's bool (type name "bool" in numpy 2, "bool_" before) is a bool, not a number.
            let numpy_bool = v.get_type().name().is_ok_and(|n| n == "bool" || n == "bool_");
            let value = if let Ok(s) = v.extract::<String>() {
                ParamValue::Choice(s)
            } else if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
                ParamValue::Bool(b.is_true())
            } else if numpy_bool {
                ParamValue::Bool(v.is_truthy()?)
            } else if let Ok(x) = v.extract::<f64>() {
                ParamValue::Number(x)
            } else {
                return Err(input_err(format!("{key} = {v}: expected a number, a bool or a text choice")));
            };
            batch.push((key, value));
        }
        let m = guard("Model.replace", || self.inner.with_changes(batch.iter().map(|(k, v)| (k.as_str(), v.clone()))).map_err(err))?;
        Ok(PyModel { inner: m })
    }

    /// Replace the synergy set by a synergy file's TOML text.
    fn with_synergy_toml(&self, text: &str, file: &str) -> PyResult<Self> {
        guard("Model.with_synergy_toml", || self.inner.with_synergy_toml(text, file).map(|inner| PyModel { inner }).map_err(err))
    }

    /// [(path, value, unit, min, max)] for every numeric parameter.
    #[allow(clippy::type_complexity)]
    fn params(&self) -> PyResult<Vec<(String, f64, &'static str, f64, f64)>> {
        guard("Model.params", || Ok(self.inner.params().into_iter().map(|p| (p.path, p.value, p.unit, p.min, p.max)).collect()))
    }

    fn choices(&self) -> PyResult<Vec<(&'static str, String)>> {
        guard("Model.choices", || Ok(self.inner.choices()))
    }

    fn get(&self, path: &str) -> PyResult<f64> {
        guard("Model.get", || self.inner.get_param(path).map_err(err))
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    #[getter]
    fn n_synergies(&self) -> usize {
        self.inner.synergies.len()
    }

    #[getter]
    fn sources(&self) -> Vec<(String, String)> {
        self.inner.sources.clone()
    }

    #[getter]
    fn ankle_height_m(&self) -> f64 {
        self.inner.body.ankle_height_m
    }

    #[getter]
    fn gravity_mps2(&self) -> f64 {
        self.inner.body.gravity_mps2
    }

    /// [(name, length_m, mass_kg, com_from_distal_m, inertia_kgm2)], shank → HAT.
    #[getter]
    fn segments(&self) -> Vec<(&'static str, f64, f64, f64, f64)> {
        SEGMENT_NAMES
            .iter()
            .zip(self.inner.segments.arr())
            .map(|(n, s)| (*n, s.length_m, s.mass_kg, s.com_from_distal_m, s.inertia_kgm2))
            .collect()
    }

    /// The synergies as dicts: weights (12,), pattern kind and parameters, shift, scale.
    fn synergies<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        guard("Model.synergies", || self.synergies_list(py))
    }

    /// Reference motion samples: (t (T,), q (T, 4), qd (T, 4)).
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard("Model.reference", || self.reference_dict(py))
    }

    /// I(θ), eq. (1) (4×4).
    fn mass_matrix<'py>(&self, py: Python<'py>, q: PyReadonlyArray1<f64>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let q = vec4(&values1(&q), "q")?;
        let m = guard("Model.mass_matrix", || {
            let chain = Chain::new(&self.inner);
            Ok(chain.mass_matrix(&chain.kinematics(&q, &Vec4::zeros())))
        })?;
        Ok(Array2::from_shape_fn((4, 4), |(i, j)| m[(i, j)]).into_pyarray(py))
    }

    /// h(θ, θ̇) + g(θ), eq. (1), so that I θ̈ + bias = τ.
    fn bias_forces<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<f64>,
        qd: PyReadonlyArray1<f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (q, qd) = (vec4(&values1(&q), "q")?, vec4(&values1(&qd), "qd")?);
        let v = guard("Model.bias_forces", || {
            let chain = Chain::new(&self.inner);
            Ok(chain.bias_forces(&chain.kinematics(&q, &qd)).as_slice().to_vec())
        })?;
        Ok(v.into_pyarray(py))
    }

    fn rigid_forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<f64>,
        qd: PyReadonlyArray1<f64>,
        tau: PyReadonlyArray1<f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (q, qd, tau) = (vec4(&values1(&q), "q")?, vec4(&values1(&qd), "qd")?, vec4(&values1(&tau), "tau")?);
        let qdd = guard("Model.rigid_forward_dynamics", || {
            let chain = Chain::new(&self.inner);
            rigid_forward_dynamics(&chain, &q, &qd, &tau).ok_or_else(|| input_err("mass matrix not positive definite".into()))
        })?;
        Ok(qdd.as_slice().to_vec().into_pyarray(py))
    }

    fn rigid_inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<f64>,
        qd: PyReadonlyArray1<f64>,
        qdd: PyReadonlyArray1<f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (q, qd, qdd) = (vec4(&values1(&q), "q")?, vec4(&values1(&qd), "qd")?, vec4(&values1(&qdd), "qdd")?);
        let tau = guard("Model.rigid_inverse_dynamics", || {
            let chain = Chain::new(&self.inner);
            Ok(rigid_inverse_dynamics(&chain, &q, &qd, &qdd).as_slice().to_vec())
        })?;
        Ok(tau.into_pyarray(py))
    }

    /// Full inverse dynamics over frames (T, 4): {torque (T,4), force_chair (T,2), force_floor (T,2)}.
    fn inverse_dynamics_frames<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<f64>,
        qd: PyReadonlyArray2<f64>,
        qdd: PyReadonlyArray2<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, qd, qdd) = (rows4(&q, "q")?, rows4(&qd, "qd")?, rows4(&qdd, "qdd")?);
        if q.len() != qd.len() || q.len() != qdd.len() {
            return Err(input_err(format!("q, qd, qdd: {} / {} / {} frames, must be equal", q.len(), qd.len(), qdd.len())));
        }
        let n = q.len();
        let frames: Vec<_> = guard("Model.inverse_dynamics_frames", || {
            let e = Engine::new(self.inner.clone());
            Ok((0..n).map(|i| inverse_dynamics(&e, &q[i], &qd[i], &qdd[i])).collect())
        })?;
        let d = PyDict::new(py);
        d.set_item("torque", Array2::from_shape_fn((n, 4), |(i, k)| frames[i].torque[k]).into_pyarray(py))?;
        d.set_item("force_chair", Array2::from_shape_fn((n, 2), |(i, k)| frames[i].force_chair[k]).into_pyarray(py))?;
        d.set_item("force_floor", Array2::from_shape_fn((n, 2), |(i, k)| frames[i].force_floor[k]).into_pyarray(py))?;
        Ok(d)
    }

    /// Muscle torque map over frames: τ_mus = B m + τ_PE; returns (B (T,4,12), τ_PE (T,4),
    /// normalised lengths (T,12), normalised velocities (T,12)).
    #[allow(clippy::type_complexity)]
    fn muscle_torque_map<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<f64>,
        qd: PyReadonlyArray2<f64>,
    ) -> PyResult<(
        Bound<'py, numpy::PyArray3<f64>>,
        Bound<'py, numpy::PyArray2<f64>>,
        Bound<'py, numpy::PyArray2<f64>>,
        Bound<'py, numpy::PyArray2<f64>>,
    )> {
        let (q, qd) = (rows4(&q, "q")?, rows4(&qd, "qd")?);
        if q.len() != qd.len() {
            return Err(input_err(format!("q, qd: {} / {} frames, must be equal", q.len(), qd.len())));
        }
        let n = q.len();
        let (maps, lv) = guard("Model.muscle_torque_map", || {
            let ms = synstand_core::muscle::MuscleSet::new(&self.inner);
            let maps: Vec<_> = (0..n).map(|i| ms.torque_map(&q[i], &qd[i])).collect();
            let lv: Vec<_> = (0..n).map(|i| ms.length_velocity(&q[i], &qd[i])).collect();
            Ok((maps, lv))
        })?;
        Ok((
            Array3::from_shape_fn((n, 4, 12), |(i, k, j)| maps[i].0[(k, j)]).into_pyarray(py),
            Array2::from_shape_fn((n, 4), |(i, k)| maps[i].1[k]).into_pyarray(py),
            Array2::from_shape_fn((n, 12), |(i, j)| lv[i].0[j]).into_pyarray(py),
            Array2::from_shape_fn((n, 12), |(i, j)| lv[i].1[j]).into_pyarray(py),
        ))
    }

    /// Moving-segment CoM (T, 2) of postures (T, 4).
    fn com_frames<'py>(&self, py: Python<'py>, q: PyReadonlyArray2<f64>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let q = rows4(&q, "q")?;
        let c: Vec<Vec2> = guard("Model.com_frames", || {
            let chain = Chain::new(&self.inner);
            Ok(q.iter().map(|q| chain.kinematics(q, &Vec4::zeros()).com).collect())
        })?;
        Ok(Array2::from_shape_fn((c.len(), 2), |(i, k)| c[i][k]).into_pyarray(py))
    }

    /// Joint points (T, 5, 2): ankle, knee, hip, lumbar, head_top.
    fn joint_positions_frames<'py>(&self, py: Python<'py>, q: PyReadonlyArray2<f64>) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let q = rows4(&q, "q")?;
        let p: Vec<_> = guard("Model.joint_positions_frames", || {
            let chain = Chain::new(&self.inner);
            Ok(q.iter().map(|q| chain.joint_positions(q)).collect())
        })?;
        Ok(Array3::from_shape_fn((p.len(), 5, 2), |(i, j, k)| p[i][j][k]).into_pyarray(py))
    }

    /// (kinetic, potential) energy of the rigid chain, J.
    fn energy(&self, q: PyReadonlyArray1<f64>, qd: PyReadonlyArray1<f64>) -> PyResult<(f64, f64)> {
        let (q, qd) = (vec4(&values1(&q), "q")?, vec4(&values1(&qd), "qd")?);
        guard("Model.energy", || Ok(Chain::new(&self.inner).energy(&q, &qd)))
    }
}

impl PyModel {
    fn synergies_list<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for syn in &self.inner.synergies {
            let d = PyDict::new(py);
            d.set_item("weights", syn.weights.to_vec().into_pyarray(py))?;
            d.set_item("onset_shift_s", syn.onset_shift_s)?;
            d.set_item("amplitude_scale", syn.amplitude_scale)?;
            match &syn.pattern {
                TemporalPattern::Trapezoid(t) => {
                    d.set_item("kind", "trapezoid")?;
                    d.set_item("trapezoid", (t.onset_s, t.rise_end_s, t.plateau_end_s, t.offset_s, t.amplitude))?;
                }
                TemporalPattern::Sampled(s) => {
                    d.set_item("kind", "sampled")?;
                    d.set_item("t0_s", s.t0_s)?;
                    d.set_item("dt_s", s.dt_s)?;
                    d.set_item("values", s.values.clone().into_pyarray(py))?;
                }
            }
            out.append(d)?;
        }
        Ok(out)
    }

    fn reference_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner.reference;
        let n = r.q_rad.len();
        let t: Vec<f64> = (0..n).map(|i| r.t0_s + i as f64 * r.dt_s).collect();
        let d = PyDict::new(py);
        d.set_item("t", t.into_pyarray(py))?;
        d.set_item("q", Array2::from_shape_fn((n, 4), |(i, k)| r.q_rad[i][k]).into_pyarray(py))?;
        d.set_item("qd", Array2::from_shape_fn((n, 4), |(i, k)| r.qd_radps[i][k]).into_pyarray(py))?;
        Ok(d)
    }
}

pub(crate) fn outcome_dict<'py>(py: Python<'py>, o: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("label", o.label.as_str())?;
    d.set_item("strategy", o.strategy.as_str())?;
    d.set_item("stays_up", o.stays_up)?;
    d.set_item("fall_direction", o.fall_direction)?;
    d.set_item("stop_reason", o.stop.as_str())?;
    let m = PyDict::new(py);
    for (n, v) in METRIC_NAMES.iter().zip(o.metrics.iter()) {
        m.set_item(*n, *v)?;
    }
    d.set_item("metrics", m)?;
    Ok(d)
}

/// Apply per-synergy onset shifts and amplitude scales (N entries each; None keeps the model's
/// value). NaN and infinities are refused, as every value outside the parameter's range.
pub(crate) fn with_shifts(model: &Model, shifts: Option<Vec<Option<f64>>>, scales: Option<Vec<Option<f64>>>) -> PyResult<Model> {
    let mut m = model.clone();
    let n = m.synergies.len();
    for (name, vals) in [("onset_shift_s", shifts), ("amplitude_scale", scales)] {
        if let Some(v) = vals {
            if v.len() != n {
                return Err(input_err(format!("{name}: {} values given, the model has {n} synergies", v.len())));
            }
            for (j, x) in v.iter().enumerate() {
                if let Some(x) = x {
                    m.set_param(&format!("synergy.{}.{name}", j + 1), *x).map_err(err)?;
                }
            }
        }
    }
    Ok(m)
}

/// The text of a file embedded in the core (the model files and the reference subject's ground
/// truth `provisional_synergies.toml`, from crates/synstand-core/assets): what an installed
/// wheel has without the source tree. (The sweep specs are Python package data.)
#[pyfunction]
fn embedded_file(name: &str) -> PyResult<String> {
    synstand_core::load::embedded_text(name).map(str::to_string).map_err(err)
}

/// Simulate; returns (trajectory dict or None, outcome dict). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (model, onset_shifts_s=None, amplitude_scales=None, duration_s=None, record=true))]
fn simulate<'py>(
    py: Python<'py>,
    model: &PyModel,
    onset_shifts_s: Option<Vec<Option<f64>>>,
    amplitude_scales: Option<Vec<Option<f64>>>,
    duration_s: Option<f64>,
    record: bool,
) -> PyResult<(Option<Bound<'py, PyDict>>, Bound<'py, PyDict>)> {
    let m = guard("simulate", || with_shifts(&model.inner, onset_shifts_s, amplitude_scales))?;
    if let Some(d) = duration_s {
        if !(d.is_finite() && d > 0.0 && d <= 120.0) {
            return Err(input_err(format!("duration_s = {d} is out of range: allowed (0, 120]")));
        }
    }
    if record {
        synstand_core::limits::check_trajectory(&m, duration_s).map_err(err)?;
    }
    let res = guard("simulate", || {
        Ok(py.detach(|| {
            let e = Engine::new(m);
            sim::simulate(&e, duration_s, record)
        }))
    })?;
    let traj = match res.trajectory {
        None => None,
        Some(mut tr) => {
            let n = tr.len();
            let d = PyDict::new(py);
            // The columns move into numpy (no copy of the trajectory is held twice).
            let put = |name: &str, v: &mut Vec<f64>, w: usize| -> PyResult<()> {
                let a = Array2::from_shape_vec((n, w), std::mem::take(v)).map_err(|e| input_err(e.to_string()))?;
                d.set_item(name, a.into_pyarray(py))
            };
            d.set_item("t", Array1::from_vec(std::mem::take(&mut tr.t)).into_pyarray(py))?;
            put("q", &mut tr.q, 4)?;
            put("qd", &mut tr.qd, 4)?;
            put("qdd", &mut tr.qdd, 4)?;
            put("reference_q", &mut tr.reference_q, 4)?;
            put("reference_qd", &mut tr.reference_qd, 4)?;
            put("synergy_activation", &mut tr.synergy_activation, tr.n_synergies)?;
            put("activation", &mut tr.activation, 12)?;
            put("torque_muscle", &mut tr.torque_muscle, 4)?;
            put("torque_postural", &mut tr.torque_postural, 4)?;
            put("torque_impedance", &mut tr.torque_impedance, 4)?;
            put("torque_intrinsic", &mut tr.torque_intrinsic, 4)?;
            put("torque_tone", &mut tr.torque_tone, 4)?;
            put("torque_resistance", &mut tr.torque_resistance, 4)?;
            put("force_chair", &mut tr.force_chair, 2)?;
            put("force_floor", &mut tr.force_floor, 2)?;
            put("com", &mut tr.com, 2)?;
            d.set_item("cop_x", Array1::from_vec(std::mem::take(&mut tr.cop_x)).into_pyarray(py))?;
            d.set_item("torque_foot", Array1::from_vec(std::mem::take(&mut tr.torque_foot)).into_pyarray(py))?;
            Some(d)
        }
    };
    Ok((traj, outcome_dict(py, &res.outcome)?))
}

/// Eq. (15) over frames: B (T,4,12), b (T,4), target m̂ (T,12), weights/lo/hi (12,).
/// Returns (activation (T,12), residual (T,4), feasible (T,) bool). T ≥ 1; every value
/// finite; weights > 0; lo ≤ hi per muscle.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn solve_activation_frames<'py>(
    py: Python<'py>,
    b_map: PyReadonlyArray3<f64>,
    b: PyReadonlyArray2<f64>,
    target: PyReadonlyArray2<f64>,
    weights: PyReadonlyArray1<f64>,
    lo: PyReadonlyArray1<f64>,
    hi: PyReadonlyArray1<f64>,
) -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray1<bool>>)> {
    let (bm, bv, tg) = (b_map.as_array(), b.as_array(), target.as_array());
    let n = bm.shape()[0];
    if bm.shape()[1..] != [4, 12] || bv.shape() != [n, 4] || tg.shape() != [n, 12] {
        return Err(input_err(format!(
            "shapes B {:?}, b {:?}, target {:?}: expected (T,4,12), (T,4), (T,12)",
            bm.shape(),
            bv.shape(),
            tg.shape()
        )));
    }
    non_empty("B, b, target", n)?;
    all_finite("B", bm.iter())?;
    all_finite("b", bv.iter())?;
    all_finite("target", tg.iter())?;
    let v12 = |a: &PyReadonlyArray1<f64>, name: &str| -> PyResult<Vec12> {
        let s = values1(a);
        if s.len() != 12 {
            return Err(input_err(format!("{name}: expected 12 values (one per muscle), got {}", s.len())));
        }
        all_finite(name, s.iter())?;
        Ok(Vec12::from_column_slice(&s))
    };
    let (w, l, h) = (v12(&weights, "weights")?, v12(&lo, "lo")?, v12(&hi, "hi")?);
    if let Some(i) = (0..12).find(|&i| !(w[i] > 0.0)) {
        return Err(input_err(format!("weights: {} = {} must be > 0", MUSCLE_NAMES[i], w[i])));
    }
    if let Some(i) = (0..12).find(|&i| l[i] > h[i]) {
        return Err(input_err(format!("lo, hi: {} has lo = {} > hi = {}: allowed lo ≤ hi", MUSCLE_NAMES[i], l[i], h[i])));
    }
    let frames: Vec<_> = (0..n)
        .map(|i| {
            let bmat = synstand_core::muscle::Mat4x12::from_fn(|k, j| bm[[i, k, j]]);
            let bvec = Vec4::from_fn(|k, _| bv[[i, k]]);
            let t = Vec12::from_fn(|j, _| tg[[i, j]]);
            (bmat, bvec, t)
        })
        .collect();
    let sols = guard("solve_activation_frames", || {
        Ok(py.detach(|| {
            use rayon::prelude::*;
            frames.par_iter().map(|(bmat, bvec, t)| solve_activations(bmat, bvec, t, &w, &l, &h)).collect::<Vec<_>>()
        }))
    })?;
    Ok((
        Array2::from_shape_fn((n, 12), |(i, j)| sols[i].activation[j]).into_pyarray(py),
        Array2::from_shape_fn((n, 4), |(i, k)| sols[i].residual[k]).into_pyarray(py),
        Array1::from_iter(sols.iter().map(|s| s.feasible)).into_pyarray(py),
    ))
}

/// Classify a given trajectory with the model's criteria: t (T,), com (T,2), hip_y (T,),
/// chair_fy (T,). Torque metrics are zero (not given). T ≥ 1, t finite and increasing,
/// hip_y and chair_fy finite; a non-finite CoM marks the run diverged from that frame on.
#[pyfunction]
fn classify<'py>(
    py: Python<'py>,
    model: &PyModel,
    t: PyReadonlyArray1<f64>,
    com: PyReadonlyArray2<f64>,
    hip_y: PyReadonlyArray1<f64>,
    chair_fy: PyReadonlyArray1<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (t, c, hy, fy) = (values1(&t), com.as_array(), values1(&hip_y), values1(&chair_fy));
    if c.shape() != [t.len(), 2] || hy.len() != t.len() || fy.len() != t.len() {
        return Err(input_err(format!(
            "t {}, com {:?}, hip_y {}, chair_fy {}: expected t (T,), com (T,2), hip_y (T,), chair_fy (T,) with the same T",
            t.len(),
            c.shape(),
            hy.len(),
            fy.len()
        )));
    }
    non_empty("t", t.len())?;
    all_finite("t", t.iter())?;
    all_finite("hip_y", hy.iter())?;
    all_finite("chair_fy", fy.iter())?;
    if let Some(i) = (1..t.len()).find(|&i| !(t[i] > t[i - 1])) {
        return Err(input_err(format!("t: t[{i}] = {} after t[{}] = {}: times must increase", t[i], i - 1, t[i - 1])));
    }
    let o = guard("classify", || {
        let mut tr = Tracker::new(model.inner.outcome, model.inner.chair.height_m);
        for i in 0..t.len() {
            let com = Vec2::new(c[[i, 0]], c[[i, 1]]);
            if !(com.x.is_finite() && com.y.is_finite()) {
                tr.mark_diverged();
                break;
            }
            tr.push(&Sample { t: t[i], com, hip_y: hy[i], chair_fy: fy[i], ..Default::default() });
        }
        Ok(tr.finish())
    })?;
    outcome_dict(py, &o)
}

/// Test hook of the boundary guard: panics inside it, on a rayon worker when `parallel`
/// (tests check that the panic arrives as a `SynstandError`).
#[pyfunction]
#[pyo3(signature = (parallel=false))]
fn _guard_selftest(py: Python<'_>, parallel: bool) -> PyResult<()> {
    guard("_guard_selftest", || {
        py.detach(|| {
            if parallel {
                use rayon::prelude::*;
                (0..4).into_par_iter().for_each(|i| {
                    if i == 3 {
                        panic!("deliberate panic on a worker")
                    }
                });
            }
            panic!("deliberate panic")
        })
    })
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(embedded_file, m)?)?;
    m.add_function(wrap_pyfunction!(solve_activation_frames, m)?)?;
    m.add_function(wrap_pyfunction!(classify, m)?)?;
    m.add_function(wrap_pyfunction!(_guard_selftest, m)?)?;
    sweep::register(m)?;
    // The hierarchy's base under its old name (`_core.SynstandError`, same class as synstand's).
    m.add("SynstandError", m.py().import("synstand.errors")?.getattr("SynstandError")?)?;
    m.add("ENGINE_VERSION", synstand_core::ENGINE_VERSION)?;
    // The build of the run loop this CPU runs (bitwise the same results in each: lib.rs `Isa`).
    m.add("ENGINE_ISA", synstand_core::Isa::best().name())?;
    m.add("JOINT_NAMES", JOINT_NAMES.to_vec())?;
    m.add("MUSCLE_NAMES", MUSCLE_NAMES.to_vec())?;
    m.add("SEGMENT_NAMES", SEGMENT_NAMES.to_vec())?;
    m.add("METRIC_NAMES", METRIC_NAMES.to_vec())?;
    m.add("SWITCH_PATHS", SWITCH_PATHS.to_vec())?;
    m.add("VARIANTS", synstand_core::load::VARIANTS.to_vec())?;
    m.add("MAX_THREADS", synstand_core::limits::MAX_THREADS)?;
    m.add("MAX_TRAJECTORY_VALUES", synstand_core::limits::MAX_TRAJECTORY_VALUES)?;
    m.add("MAX_EXTENDS_DEPTH", synstand_core::load::MAX_EXTENDS_DEPTH)?;
    Ok(())
}
