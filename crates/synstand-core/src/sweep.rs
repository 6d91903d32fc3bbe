//! Sweeps: many points of one base model, run in parallel, returned in point order.
//!
//! A sweep's points are the cartesian product of *blocks*; a block is a table of rows over
//! one or more parameter paths (a grid axis is a one-column block; a random design over k
//! parameters is one k-column block). The last block varies fastest. Point `i` is decoded
//! from its index alone, so any subset of points (a chunk, a probe, a resumed remainder) can
//! run on any thread in any order: each point is an independent deterministic simulation,
//! and results are collected by point index. This is why a sweep is bitwise identical
//! whatever the thread count, chunking or interruption.
//!
//! Dotted paths are resolved once, when the plan is built: the onset shift and amplitude
//! scale of a synergy (the bulk of every sweep) are set straight into the model field; other
//! paths go through [`Model::set_param`]. Every axis value is range-checked once up front.

use crate::error::{ModelError, Result};
use crate::forward::Engine;
use crate::model::{range_text, Model};
use crate::outcome::{Label, Outcome, StopReason, Strategy};
use crate::sim::simulate;
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Boolean switches addressable as 0/1 (defined with the parameter registry).
pub use crate::model::SWITCH_PATHS;

/// Fall directions after success, as coded in sweep results (index = code).
pub const FALL_DIRECTIONS: [&str; 4] = ["", "forward", "backward", "down"];
/// Strategies as coded in sweep results (index = code).
pub const STRATEGIES: [Strategy; 3] = [Strategy::Momentum, Strategy::Stabilisation, Strategy::None];

/// Version of the run-id recipe (bump when what is hashed changes).
const RUN_ID_TAG: &[u8] = b"synstand-run-id/1\0";

/// One block of the cartesian product: `rows` rows over `paths`, row-major values.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    pub paths: Vec<String>,
    pub values: Vec<f64>,
}

impl Block {
    pub fn rows(&self) -> usize {
        if self.paths.is_empty() {
            0
        } else {
            self.values.len() / self.paths.len()
        }
    }
}

/// Where a swept value goes in the model.
#[derive(Debug, Clone, PartialEq)]
enum Slot {
    SynergyShift(usize),
    SynergyScale(usize),
    /// Any other path: [`Model::set_param`] (numeric parameters and 0/1 switches).
    Generic(String),
}

impl Slot {
    fn set(&self, m: &mut Model, v: f64) -> Result<()> {
        match self {
            Slot::SynergyShift(j) => m.synergies[*j].onset_shift_s = v,
            Slot::SynergyScale(j) => m.synergies[*j].amplitude_scale = v,
            Slot::Generic(p) => m.set_param(p, v)?,
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
struct Axis {
    path: String,
    slot: Slot,
    /// Index of this path in the model's value vector (params() then switches).
    value_index: usize,
}

/// The result of one point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    pub point: u64,
    pub outcome: Outcome,
    pub run_id: [u8; 32],
}

/// A downsampled trajectory: every `stride`-th recorded row, and always the last.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointTrajectory {
    pub t: Vec<f64>,
    /// (rows, 4) row-major joint angles.
    pub q: Vec<f64>,
    /// (rows, 2) row-major CoM of the moving segments.
    pub com: Vec<f64>,
}

/// A validated sweep: base model, blocks, duration. Cheap to share between threads.
#[derive(Debug, Clone)]
pub struct Plan {
    base: Model,
    duration_s: Option<f64>,
    blocks: Vec<Block>,
    /// Stride (in points) of each block: product of the rows of the later blocks.
    strides: Vec<u64>,
    axes: Vec<Axis>,
    n_points: u64,
    /// All numeric parameter values of the base model (params() order), then the switches.
    base_values: Vec<f64>,
    /// Hash state after the model's non-numeric content and the parameter names.
    id_prefix: Sha256,
    /// Every axis is a synergy shift/scale slot (no per-point validation needed).
    fast_only: bool,
}

/// Digest of everything in a model that is not a numeric parameter (name, choices, data
/// sources, reference samples, sampled patterns…) plus the list of parameter paths.
fn structure_digest(m: &Model) -> Result<[u8; 32]> {
    let mut skeleton = m.clone();
    for p in m.params() {
        skeleton.set_param(&p.path, p.min)?;
    }
    for s in SWITCH_PATHS {
        skeleton.set_param(s, 0.0)?;
    }
    let mut h = Sha256::new();
    h.update(format!("{skeleton:?}").as_bytes());
    for p in m.params() {
        h.update(p.path.as_bytes());
        h.update([0u8]);
    }
    Ok(h.finalize().into())
}

fn model_values(m: &Model) -> Result<(Vec<String>, Vec<f64>)> {
    let mut names = Vec::new();
    let mut values = Vec::new();
    for p in m.params() {
        names.push(p.path);
        values.push(p.value);
    }
    for s in SWITCH_PATHS {
        names.push(s.to_string());
        values.push(m.get_param(s)?);
    }
    Ok((names, values))
}

/// Canonical f64 for hashing: −0 and +0 are the same parameter value.
fn canon(v: f64) -> u64 {
    if v == 0.0 {
        0
    } else {
        v.to_bits()
    }
}

/// A stable digest of a whole model (structure + every numeric value + switches) and the
/// engine version: what a sweep directory records to refuse a different model on resume.
pub fn model_digest(m: &Model) -> Result<String> {
    let mut h = Sha256::new();
    h.update(b"synstand-model/1\0");
    h.update(crate::ENGINE_VERSION.as_bytes());
    h.update([0u8]);
    h.update(structure_digest(m)?);
    for v in model_values(m)?.1 {
        h.update(canon(v).to_le_bytes());
    }
    Ok(hex(&h.finalize()))
}

pub fn hex(bytes: &[u8]) -> String {
    const D: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(D[(b >> 4) as usize] as char);
        s.push(D[(b & 15) as usize] as char);
    }
    s
}

fn resolve(m: &Model, path: &str) -> Option<Slot> {
    let rest = path.strip_prefix("synergy.")?;
    let (k, field) = rest.split_once('.')?;
    let k: usize = k.parse().ok()?;
    if k == 0 || k > m.synergies.len() {
        return None;
    }
    match field {
        "onset_shift_s" => Some(Slot::SynergyShift(k - 1)),
        "amplitude_scale" => Some(Slot::SynergyScale(k - 1)),
        _ => None,
    }
}

impl Plan {
    /// Build a plan. Checks: every path is a parameter of `base`, appears once, every value is
    /// finite and in the parameter's range, every block is rectangular and non-empty.
    pub fn new(base: Model, blocks: Vec<Block>, duration_s: Option<f64>) -> Result<Plan> {
        if let Some(d) = duration_s {
            if !(d.is_finite() && d > 0.0 && d <= 120.0) {
                return Err(ModelError::OutOfRange { key: "sweep.duration_s".into(), value: d, allowed: "(0, 120]".into() });
            }
        }
        base.validate()?;
        let (names, base_values) = model_values(&base)?;
        let params = base.params();
        let mut axes: Vec<Axis> = Vec::new();
        for b in &blocks {
            if b.paths.is_empty() {
                return Err(ModelError::invalid("axes", "a block has no parameter paths"));
            }
            if b.values.len() % b.paths.len() != 0 || b.values.is_empty() {
                return Err(ModelError::invalid(
                    b.paths[0].clone(),
                    format!("{} values for {} columns: not a non-empty table", b.values.len(), b.paths.len()),
                ));
            }
            for (c, path) in b.paths.iter().enumerate() {
                if axes.iter().any(|a| &a.path == path) {
                    return Err(ModelError::invalid(path.clone(), "swept twice: each parameter may be one axis only"));
                }
                let value_index = match names.iter().position(|n| n == path) {
                    Some(i) => i,
                    None => {
                        return Err(base
                            .clone()
                            .set_param(path, f64::NAN)
                            .err()
                            .unwrap_or_else(|| ModelError::UnknownKey { key: path.clone(), hint: String::new() }))
                    }
                };
                // Range check every value of the column once (switches: set_param checks 0/1).
                for r in 0..b.rows() {
                    let v = b.values[r * b.paths.len() + c];
                    if let Some(p) = params.get(value_index) {
                        if !v.is_finite() {
                            return Err(ModelError::NotFinite { key: path.clone(), value: v, allowed: range_text(p.min, p.max, p.unit) });
                        }
                        if v < p.min || v > p.max {
                            return Err(ModelError::OutOfRange { key: path.clone(), value: v, allowed: range_text(p.min, p.max, p.unit) });
                        }
                    } else {
                        base.clone().set_param(path, v)?;
                    }
                }
                let slot = resolve(&base, path).unwrap_or_else(|| Slot::Generic(path.clone()));
                axes.push(Axis { path: path.clone(), slot, value_index });
            }
        }
        let mut strides = vec![1u64; blocks.len()];
        let mut n: u64 = 1;
        for (i, b) in blocks.iter().enumerate().rev() {
            strides[i] = n;
            n = n.checked_mul(b.rows() as u64).ok_or_else(|| ModelError::invalid("axes", "the number of points overflows 64 bits"))?;
        }
        let mut id_prefix = Sha256::new();
        id_prefix.update(RUN_ID_TAG);
        id_prefix.update(crate::ENGINE_VERSION.as_bytes());
        id_prefix.update([0u8]);
        id_prefix.update(structure_digest(&base)?);
        let fast_only = axes.iter().all(|a| !matches!(a.slot, Slot::Generic(_)));
        Ok(Plan { base, duration_s, blocks, strides, axes, n_points: n, base_values, id_prefix, fast_only })
    }

    pub fn n_points(&self) -> u64 {
        self.n_points
    }

    pub fn n_axes(&self) -> usize {
        self.axes.len()
    }

    pub fn axis_paths(&self) -> Vec<String> {
        self.axes.iter().map(|a| a.path.clone()).collect()
    }

    pub fn base(&self) -> &Model {
        &self.base
    }

    /// The duration each point runs (the override, or the model's own).
    pub fn duration_s(&self) -> f64 {
        self.duration_s.unwrap_or(self.base.simulation.duration_s)
    }

    fn check_index(&self, i: u64) -> Result<()> {
        if i >= self.n_points {
            return Err(ModelError::invalid("point", format!("index {i} out of range: the sweep has {} points", self.n_points)));
        }
        Ok(())
    }

    /// Axis values of point `i`, in axis order.
    pub fn point_values(&self, i: u64) -> Result<Vec<f64>> {
        self.check_index(i)?;
        let mut out = Vec::with_capacity(self.axes.len());
        for (b, stride) in self.blocks.iter().zip(&self.strides) {
            let r = ((i / stride) % b.rows() as u64) as usize;
            out.extend_from_slice(&b.values[r * b.paths.len()..(r + 1) * b.paths.len()]);
        }
        Ok(out)
    }

    fn describe(&self, vals: &[f64]) -> String {
        self.axes.iter().zip(vals).map(|(a, v)| format!("{} = {v}", a.path)).collect::<Vec<_>>().join(", ")
    }

    /// The model of point `i` (validated: cross-field constraints hold).
    ///
    /// When every axis is a synergy onset shift or amplitude scale, the full validation is
    /// skipped: the base model was validated, every axis value was range-checked when the
    /// plan was built, and these two fields take part in no cross-field rule.
    pub fn model_at(&self, i: u64) -> Result<Model> {
        let vals = self.point_values(i)?;
        let mut m = self.base.clone();
        for (a, v) in self.axes.iter().zip(&vals) {
            a.slot.set(&mut m, *v)?;
        }
        if !self.fast_only {
            m.validate().map_err(|e| ModelError::invalid(format!("sweep point {i}"), format!("{} → {e}", self.describe(&vals))))?;
        }
        Ok(m)
    }

    /// Run id of point `i`: sha256 of the engine version, the model's structure, the effective
    /// duration and every effective numeric parameter value. Equal models give equal ids,
    /// whichever sweep (axes, base values) they come from.
    pub fn run_id(&self, i: u64) -> Result<[u8; 32]> {
        let vals = self.point_values(i)?;
        Ok(self.run_id_of(&vals))
    }

    fn run_id_of(&self, vals: &[f64]) -> [u8; 32] {
        let mut h = self.id_prefix.clone();
        h.update(canon(self.duration_s()).to_le_bytes());
        let mut eff = self.base_values.clone();
        for (a, v) in self.axes.iter().zip(vals) {
            eff[a.value_index] = *v;
        }
        let mut buf = Vec::with_capacity(eff.len() * 8);
        for v in eff {
            buf.extend_from_slice(&canon(v).to_le_bytes());
        }
        h.update(&buf);
        h.finalize().into()
    }

    /// Simulate point `i` (no trajectory recorded).
    pub fn run_point(&self, i: u64) -> Result<PointResult> {
        let vals = self.point_values(i)?;
        let m = self.model_at(i)?;
        let e = Engine::new(m);
        let res = simulate(&e, self.duration_s, false);
        Ok(PointResult { point: i, outcome: res.outcome, run_id: self.run_id_of(&vals) })
    }

    /// Simulate the given points on `pool`; results in the order of `points`.
    /// On an error, the error of the first failing point (in `points` order) is returned.
    pub fn run(&self, points: &[u64], pool: &rayon::ThreadPool) -> Result<Vec<PointResult>> {
        let never = AtomicBool::new(false);
        Ok(self.run_cancellable(points, pool, &never, &AtomicU64::new(0))?.expect("never cancelled"))
    }

    /// [`Plan::run`] that stops early once `cancel` is set (checked before each point):
    /// `Ok(None)` then, the points in flight finishing first. Points are handed out one at a
    /// time, so threads never wait on each other until the last point of the call. `done`
    /// counts the finished points (for a live progress display).
    pub fn run_cancellable(
        &self,
        points: &[u64],
        pool: &rayon::ThreadPool,
        cancel: &AtomicBool,
        done: &AtomicU64,
    ) -> Result<Option<Vec<PointResult>>> {
        let r: Result<Vec<Option<PointResult>>> = pool.install(|| {
            points
                .par_iter()
                .with_max_len(1)
                .map(|&i| {
                    if cancel.load(Ordering::Relaxed) {
                        return Ok(None);
                    }
                    let r = self.run_point(i).map(Some);
                    done.fetch_add(1, Ordering::Relaxed);
                    r
                })
                .collect()
        });
        let r = r?;
        if cancel.load(Ordering::Relaxed) {
            return Ok(None);
        }
        Ok(Some(r.into_iter().map(|x| x.expect("not cancelled: every point ran")).collect()))
    }

    /// Check that every point's model is valid (cross-field constraints), in parallel.
    /// Returns the error of the lowest failing point index.
    pub fn check(&self, pool: &rayon::ThreadPool) -> Result<()> {
        let first = pool
            .install(|| (0..self.n_points).into_par_iter().filter_map(|i| self.model_at(i).err().map(|e| (i, e))).min_by_key(|(i, _)| *i));
        match first {
            Some((_, e)) => Err(e),
            None => Ok(()),
        }
    }

    /// Simulate point `i` recording its trajectory, downsampled to every `stride`-th row (and
    /// the last row). The outcome is the same as [`Plan::run_point`]'s.
    pub fn trajectory(&self, i: u64, stride: usize) -> Result<(Outcome, PointTrajectory)> {
        let stride = stride.max(1);
        let e = Engine::new(self.model_at(i)?);
        let res = simulate(&e, self.duration_s, true);
        let tr = res.trajectory.expect("record = true gives a trajectory");
        let n = tr.len();
        let mut out = PointTrajectory::default();
        let mut rows: Vec<usize> = (0..n).step_by(stride).collect();
        if n > 0 && rows.last() != Some(&(n - 1)) {
            rows.push(n - 1);
        }
        for r in rows {
            out.t.push(tr.t[r]);
            out.q.extend_from_slice(&tr.q[4 * r..4 * r + 4]);
            out.com.extend_from_slice(&tr.com[2 * r..2 * r + 2]);
        }
        Ok((res.outcome, out))
    }
}

/// Code of a label in sweep results (index into [`Label::ALL`]).
pub fn label_code(l: Label) -> u8 {
    Label::ALL.iter().position(|x| *x == l).expect("every label is in Label::ALL") as u8
}

pub fn strategy_code(s: Strategy) -> u8 {
    STRATEGIES.iter().position(|x| *x == s).expect("every strategy is listed") as u8
}

/// Code of a stop reason in sweep results (index into [`StopReason::ALL`]).
pub fn stop_reason_code(s: StopReason) -> u8 {
    StopReason::ALL.iter().position(|x| *x == s).expect("every stop reason is in StopReason::ALL") as u8
}

pub fn fall_direction_code(d: &str) -> u8 {
    FALL_DIRECTIONS.iter().position(|x| *x == d).unwrap_or(0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(n: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap()
    }

    fn grid() -> Plan {
        let m = Model::default();
        Plan::new(
            m,
            vec![
                Block { paths: vec!["synergy.3.onset_shift_s".into()], values: vec![-0.1, 0.0, 0.1] },
                Block { paths: vec!["chair.height_m".into(), "synergy.2.amplitude_scale".into()], values: vec![0.5, 0.9, 0.6, 1.1] },
            ],
            Some(0.3),
        )
        .unwrap()
    }

    #[test]
    fn decoding_is_cartesian_last_block_fastest() {
        let p = grid();
        assert_eq!(p.n_points(), 6);
        assert_eq!(p.point_values(0).unwrap(), vec![-0.1, 0.5, 0.9]);
        assert_eq!(p.point_values(1).unwrap(), vec![-0.1, 0.6, 1.1]);
        assert_eq!(p.point_values(5).unwrap(), vec![0.1, 0.6, 1.1]);
        assert!(p.point_values(6).is_err());
    }

    #[test]
    fn fast_slots_equal_set_param() {
        let p = grid();
        for i in 0..p.n_points() {
            let vals = p.point_values(i).unwrap();
            let mut m = Model::default();
            for (path, v) in p.axis_paths().iter().zip(&vals) {
                m.set_param(path, *v).unwrap();
            }
            assert_eq!(p.model_at(i).unwrap(), m);
        }
    }

    #[test]
    fn fast_only_points_are_valid_models() {
        let m = Model::default();
        let p = Plan::new(
            m,
            vec![
                Block { paths: vec!["synergy.1.onset_shift_s".into()], values: vec![-5.0, 5.0] },
                Block { paths: vec!["synergy.2.amplitude_scale".into()], values: vec![0.0, 10.0] },
            ],
            None,
        )
        .unwrap();
        assert!(p.fast_only);
        for i in 0..p.n_points() {
            p.model_at(i).unwrap().validate().unwrap();
        }
        assert!(!grid().fast_only);
    }

    #[test]
    fn results_do_not_depend_on_threads_or_order() {
        let p = grid();
        let idx: Vec<u64> = (0..p.n_points()).collect();
        let a = p.run(&idx, &pool(1)).unwrap();
        let b = p.run(&idx, &pool(2)).unwrap();
        let rev: Vec<u64> = idx.iter().rev().copied().collect();
        let mut c = p.run(&rev, &pool(2)).unwrap();
        c.reverse();
        let bits = |r: &Vec<PointResult>| {
            r.iter().map(|x| (x.point, x.run_id, x.outcome.label, x.outcome.metrics.map(f64::to_bits))).collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(bits(&a), bits(&c));
    }

    #[test]
    fn a_cancelled_run_returns_none() {
        let p = grid();
        let cancel = AtomicBool::new(true);
        assert!(p.run_cancellable(&[0, 1, 2], &pool(2), &cancel, &AtomicU64::new(0)).unwrap().is_none());
    }

    #[test]
    fn run_ids_identify_the_effective_model() {
        let p = grid();
        let ids: std::collections::HashSet<_> = (0..p.n_points()).map(|i| p.run_id(i).unwrap()).collect();
        assert_eq!(ids.len(), 6);
        // The same effective model reached from another sweep gets the same id.
        let base = Model::default();
        let mut base2 = base.clone();
        base2.set_param("chair.height_m", 0.5).unwrap();
        base2.set_param("synergy.2.amplitude_scale", 0.9).unwrap();
        let q = Plan::new(base2, vec![Block { paths: vec!["synergy.3.onset_shift_s".into()], values: vec![-0.1] }], Some(0.3)).unwrap();
        assert_eq!(q.run_id(0).unwrap(), p.run_id(0).unwrap());
        // A different duration is a different run.
        let r = Plan::new(base, vec![Block { paths: vec!["synergy.3.onset_shift_s".into()], values: vec![-0.1] }], Some(0.4)).unwrap();
        assert_ne!(r.run_id(0).unwrap(), p.run_id(0).unwrap());
    }

    #[test]
    fn run_ids_change_with_the_rest_of_the_model() {
        let one = |m: Model| {
            Plan::new(m, vec![Block { paths: vec!["synergy.3.onset_shift_s".into()], values: vec![0.0] }], None).unwrap().run_id(0).unwrap()
        };
        let base = Model::default();
        let id = one(base.clone());
        let mut a = base.clone();
        a.set_param("chair.stiffness_npm", 12_000.0).unwrap();
        let mut b = base.clone();
        b.set_choice("muscle_law.passive_law", "paper_scan").unwrap();
        let mut c = base.clone();
        c.reference.q_rad[3][1] += 1e-9;
        let mut d = base.clone();
        d.set_param("outcome.early_stop", 1.0 - base.get_param("outcome.early_stop").unwrap()).unwrap();
        for (what, m) in [("a parameter", a), ("a choice", b), ("the reference", c), ("a switch", d)] {
            assert_ne!(one(m.clone()), id, "{what}");
            assert_ne!(model_digest(&m).unwrap(), model_digest(&base).unwrap(), "{what}");
        }
        assert_eq!(one(base.clone()), id);
    }

    #[test]
    fn bad_plans_name_the_key() {
        let m = Model::default();
        let one = |path: &str, v: f64| {
            Plan::new(m.clone(), vec![Block { paths: vec![path.into()], values: vec![v] }], None).unwrap_err().to_string()
        };
        assert!(one("chair.heigth_m", 0.5).contains("chair.heigth_m"));
        assert!(one("chair.height_m", 5.0).contains("out of range"));
        assert!(one("chair.height_m", f64::NAN).contains("not a finite"));
        assert!(one("chair.enabled", 0.5).contains("chair.enabled"));
        let dup = Plan::new(
            m.clone(),
            vec![
                Block { paths: vec!["chair.height_m".into()], values: vec![0.5] },
                Block { paths: vec!["chair.height_m".into()], values: vec![0.6] },
            ],
            None,
        );
        assert!(dup.unwrap_err().to_string().contains("swept twice"));
    }

    #[test]
    fn trajectory_outcome_matches_summary() {
        let p = grid();
        let r = p.run_point(2).unwrap();
        let (o, tr) = p.trajectory(2, 10).unwrap();
        assert_eq!(o.metrics.map(f64::to_bits), r.outcome.metrics.map(f64::to_bits));
        assert_eq!(tr.q.len(), tr.t.len() * 4);
        assert_eq!(tr.com.len(), tr.t.len() * 2);
    }
}
