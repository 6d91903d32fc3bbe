//! Sweep bindings: `SweepEngine` wraps a core [`Plan`] and a local rayon pool of the
//! requested size. Points run with the GIL released while the calling thread checks for
//! Ctrl-C every 50 ms; results come back as numpy columns in point order.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;
use synstand_core::outcome::{Label, StopReason, METRIC_NAMES};
use synstand_core::sweep::{self, Block, Plan, PointResult};

use crate::{err, guard, PyModel};

#[pyclass(name = "SweepEngine", module = "synstand._core", frozen)]
pub struct PySweepEngine {
    plan: Plan,
    pool: rayon::ThreadPool,
    threads: usize,
}

fn value_err(msg: String) -> PyErr {
    crate::input_err(msg)
}

/// A point index or count given as a Python int (taken as i128 so that a negative or huge
/// value is a `SynstandError` naming the argument, not an `OverflowError`).
fn index(v: i128, name: &str) -> PyResult<u64> {
    u64::try_from(v).map_err(|_| value_err(format!("{name} = {v} is out of range: allowed 0..={}", u64::MAX)))
}

impl PySweepEngine {
    fn run_points<'py>(&self, py: Python<'py>, points: Vec<u64>, progress: Option<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyDict>> {
        // The points run on the pool from a helper thread; this (Python) thread waits with the
        // GIL released and checks for Ctrl-C every 50 ms. On a signal the run is cancelled:
        // the points in flight finish, nothing is returned, the KeyboardInterrupt propagates.
        let cancel = AtomicBool::new(false);
        let done = AtomicU64::new(0);
        let (tx, rx) = mpsc::channel();
        let results: Vec<PointResult> = std::thread::scope(|s| -> PyResult<Vec<PointResult>> {
            let (plan, pool, cancel, points, done) = (&self.plan, &self.pool, &cancel, &points, &done);
            s.spawn(move || {
                let _ = tx.send(plan.run_cancellable(points, pool, cancel, done));
            });
            let mut rx = rx;
            loop {
                let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
                rx = back;
                match got {
                    Ok(r) => return r.map_err(err)?.ok_or_else(|| value_err("sweep run cancelled".into())),
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        let mut r = py.check_signals();
                        if let (Ok(()), Some(f)) = (&r, &progress) {
                            r = f.call1((done.load(Ordering::Relaxed),)).map(|_| ());
                        }
                        if let Err(e) = r {
                            cancel.store(true, Ordering::Relaxed);
                            let _ = py.detach(move || rx.recv());
                            return Err(e);
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        return Err(value_err("sweep worker thread ended without a result".into()))
                    }
                }
            }
        })?;
        let n = results.len();
        let k = self.plan.n_axes();
        let mut values = Vec::with_capacity(n * k);
        for r in &results {
            values.extend(self.plan.point_values(r.point).map_err(err)?);
        }
        let d = PyDict::new(py);
        d.set_item("point_index", results.iter().map(|r| r.point).collect::<Vec<u64>>().into_pyarray(py))?;
        d.set_item("values", Array2::from_shape_vec((n, k), values).map_err(|e| value_err(e.to_string()))?.into_pyarray(py))?;
        d.set_item("label", results.iter().map(|r| sweep::label_code(r.outcome.label)).collect::<Vec<u8>>().into_pyarray(py))?;
        d.set_item("strategy", results.iter().map(|r| sweep::strategy_code(r.outcome.strategy)).collect::<Vec<u8>>().into_pyarray(py))?;
        d.set_item("stays_up", results.iter().map(|r| r.outcome.stays_up).collect::<Vec<bool>>().into_pyarray(py))?;
        d.set_item(
            "fall_direction",
            results.iter().map(|r| sweep::fall_direction_code(r.outcome.fall_direction)).collect::<Vec<u8>>().into_pyarray(py),
        )?;
        d.set_item("stop_reason", results.iter().map(|r| sweep::stop_reason_code(r.outcome.stop)).collect::<Vec<u8>>().into_pyarray(py))?;
        let nm = METRIC_NAMES.len();
        let metrics: Vec<f64> = results.iter().flat_map(|r| r.outcome.metrics).collect();
        d.set_item("metrics", Array2::from_shape_vec((n, nm), metrics).map_err(|e| value_err(e.to_string()))?.into_pyarray(py))?;
        d.set_item("run_id", results.iter().map(|r| sweep::hex(&r.run_id)).collect::<Vec<String>>())?;
        Ok(d)
    }
}

#[pymethods]
impl PySweepEngine {
    /// blocks: [(paths, values (rows, len(paths)))]; the points are their cartesian product,
    /// the last block fastest. duration_s None = the model's own. threads ≥ 1.
    #[new]
    #[pyo3(signature = (model, blocks, duration_s=None, threads=1))]
    fn new(model: &PyModel, blocks: Vec<(Vec<String>, PyReadonlyArray2<f64>)>, duration_s: Option<f64>, threads: i128) -> PyResult<Self> {
        let threads = synstand_core::limits::check_threads(threads).map_err(err)?;
        let mut bs = Vec::with_capacity(blocks.len());
        for (paths, vals) in blocks {
            let a = vals.as_array();
            if a.ncols() != paths.len() {
                return Err(value_err(format!("block {paths:?}: values have {} columns, expected {}", a.ncols(), paths.len())));
            }
            bs.push(Block { paths, values: a.iter().copied().collect() });
        }
        let plan = guard("SweepEngine", || Plan::new(model.inner.clone(), bs, duration_s).map_err(err))?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("synstand-sweep-{i}"))
            .build()
            .map_err(|e| value_err(format!("cannot start {threads} threads: {e}")))?;
        Ok(PySweepEngine { plan, pool, threads })
    }

    #[getter]
    fn n_points(&self) -> u64 {
        self.plan.n_points()
    }

    #[getter]
    fn axis_paths(&self) -> Vec<String> {
        self.plan.axis_paths()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    #[getter]
    fn duration_s(&self) -> f64 {
        self.plan.duration_s()
    }

    /// Run points start..end (one chunk). Returns numpy columns in point order.
    /// `progress(n_done)` is called every 50 ms while the chunk runs (points of this call).
    #[pyo3(signature = (start, end, progress=None))]
    fn run<'py>(&self, py: Python<'py>, start: i128, end: i128, progress: Option<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyDict>> {
        let (start, end) = (index(start, "start")?, index(end, "end")?);
        if start > end || end > self.plan.n_points() {
            return Err(value_err(format!("points {start}..{end}: allowed within 0..{}", self.plan.n_points())));
        }
        synstand_core::limits::check_points_per_call(end - start).map_err(err)?;
        guard("SweepEngine.run", || self.run_points(py, (start..end).collect(), progress))
    }

    /// Run the given point indices (e.g. a timing probe), results in the given order.
    fn run_indices<'py>(&self, py: Python<'py>, indices: PyReadonlyArray1<u64>) -> PyResult<Bound<'py, PyDict>> {
        let idx: Vec<u64> = indices.as_array().iter().copied().collect();
        if let Some(i) = idx.iter().find(|i| **i >= self.plan.n_points()) {
            return Err(value_err(format!("point {i} out of range: the sweep has {} points", self.plan.n_points())));
        }
        synstand_core::limits::check_points_per_call(idx.len() as u64).map_err(err)?;
        guard("SweepEngine.run_indices", || self.run_points(py, idx, None))
    }

    /// Validate every point's model (cross-field constraints), in parallel.
    fn check(&self, py: Python<'_>) -> PyResult<()> {
        guard("SweepEngine.check", || py.detach(|| self.plan.check(&self.pool)).map_err(err))
    }

    /// Axis values of points start..end, (n, n_axes).
    fn point_values<'py>(&self, py: Python<'py>, start: i128, end: i128) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let (start, end) = (index(start, "start")?, index(end, "end")?);
        if start > end || end > self.plan.n_points() {
            return Err(value_err(format!("points {start}..{end}: allowed within 0..{}", self.plan.n_points())));
        }
        let k = self.plan.n_axes();
        let values = (end - start).saturating_mul(k as u64);
        if values > synstand_core::limits::MAX_TRAJECTORY_VALUES {
            return Err(value_err(format!(
                "points {start}..{end}: {values} values exceed the limit of {} per call: ask for fewer points at a time",
                synstand_core::limits::MAX_TRAJECTORY_VALUES
            )));
        }
        let mut v = Vec::new();
        for i in start..end {
            v.extend(self.plan.point_values(i).map_err(err)?);
        }
        Ok(Array2::from_shape_vec(((end - start) as usize, k), v).map_err(|e| value_err(e.to_string()))?.into_pyarray(py))
    }

    /// The model of one point (as `synstand._core.Model`).
    fn model_at(&self, i: i128) -> PyResult<PyModel> {
        let i = index(i, "i")?;
        guard("SweepEngine.model_at", || self.plan.model_at(i).map(|inner| PyModel { inner }).map_err(err))
    }

    /// Downsampled trajectories of the given points (every `stride`-th 1 ms row and the last):
    /// {point_index (R,), t (R,), q (R, 4), com (R, 2)} stacked over points, in the given order.
    fn trajectories<'py>(&self, py: Python<'py>, indices: PyReadonlyArray1<u64>, stride: i128) -> PyResult<Bound<'py, PyDict>> {
        // A stride beyond the rows keeps the first and last row only (so a huge one is no error).
        if stride < 1 {
            return Err(value_err(format!("stride = {stride} is out of range: allowed ≥ 1")));
        }
        let stride = usize::try_from(stride).unwrap_or(usize::MAX);
        let idx: Vec<u64> = indices.as_array().iter().copied().collect();
        if let Some(i) = idx.iter().find(|i| **i >= self.plan.n_points()) {
            return Err(value_err(format!("point {i} out of range: the sweep has {} points", self.plan.n_points())));
        }
        // Bounds before work: each point records its whole trajectory before it is strided,
        // and the strided rows of all points are stacked (t, q, com: 7 values a row).
        // (A point's step may be an axis, so each point's model is checked.)
        let limit = synstand_core::limits::MAX_TRAJECTORY_VALUES;
        let duration = Some(self.plan.duration_s());
        let mut stacked: u64 = 0;
        for &i in &idx {
            let m = self.plan.model_at(i).map_err(err)?;
            synstand_core::limits::check_trajectory(&m, duration).map_err(err)?;
            let kept = synstand_core::limits::trajectory_rows(&m, duration).div_ceil(stride.max(1) as u64) + 1;
            stacked = stacked.saturating_add(kept.saturating_mul(7));
        }
        if stacked > limit {
            return Err(value_err(format!(
                "{} trajectories at stride {stride}: {stacked} values exceed the limit of {limit}: use a larger stride or ask for fewer points at a time",
                idx.len()
            )));
        }
        let trs = guard("SweepEngine.trajectories", || {
            Ok(py.detach(|| {
                use rayon::prelude::*;
                self.pool.install(|| {
                    idx.par_iter().map(|&i| self.plan.trajectory(i, stride).map(|(_, t)| (i, t))).collect::<Result<Vec<_>, _>>()
                })
            }))
        })?;
        let trs = trs.map_err(err)?;
        let (mut pi, mut t, mut q, mut com) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (i, tr) in &trs {
            pi.extend(std::iter::repeat(*i).take(tr.t.len()));
            t.extend_from_slice(&tr.t);
            q.extend_from_slice(&tr.q);
            com.extend_from_slice(&tr.com);
        }
        let r = t.len();
        let d = PyDict::new(py);
        d.set_item("point_index", pi.into_pyarray(py))?;
        d.set_item("t", t.into_pyarray(py))?;
        d.set_item("q", Array2::from_shape_vec((r, 4), q).map_err(|e| value_err(e.to_string()))?.into_pyarray(py))?;
        d.set_item("com", Array2::from_shape_vec((r, 2), com).map_err(|e| value_err(e.to_string()))?.into_pyarray(py))?;
        Ok(d)
    }
}

/// Stable digest of a whole model (structure, every value, engine version), hex.
#[pyfunction]
fn model_digest(model: &PyModel) -> PyResult<String> {
    guard("model_digest", || sweep::model_digest(&model.inner).map_err(err))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySweepEngine>()?;
    m.add("MAX_POINTS_PER_CALL", synstand_core::limits::MAX_POINTS_PER_CALL)?;
    m.add_function(wrap_pyfunction!(model_digest, m)?)?;
    m.add("LABEL_NAMES", Label::ALL.iter().map(|l| l.as_str()).collect::<Vec<_>>())?;
    m.add("STRATEGY_NAMES", sweep::STRATEGIES.iter().map(|s| s.as_str()).collect::<Vec<_>>())?;
    m.add("FALL_DIRECTIONS", sweep::FALL_DIRECTIONS.to_vec())?;
    m.add("STOP_REASONS", StopReason::ALL.iter().map(|s| s.as_str()).collect::<Vec<_>>())?;
    Ok(())
}
