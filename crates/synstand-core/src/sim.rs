//! A whole run: initial state → RK4 steps with the delay line → trajectory and outcome.

use crate::chair::{knee_chair_depth, knee_contact_torques, knee_face_depth};
use crate::foot;
use crate::forward::{dispatch, part, Control, Engine, Fill, Outputs, State, TimeInputs, BOND_AT, STRETCH_AT};
use crate::integrator::rk4_step;
use crate::model::{ComBody, Model, Reference, Resistance, N_MUSCLES};
use crate::muscle::Vec12;
use crate::outcome::{Outcome, Sample, StopReason, Tracker};
use crate::postural::DelayLine;
use crate::reference;
use crate::skeletal::{Vec2, Vec4};
use crate::stance::StanceMemory;
use crate::synergy;
use crate::Isa;

/// Recorded trajectory, row-major columns (one row per accepted step, plus the final state).
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    pub n_synergies: usize,
    pub t: Vec<f64>,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
    pub reference_q: Vec<f64>,
    pub reference_qd: Vec<f64>,
    pub synergy_activation: Vec<f64>,
    pub activation: Vec<f64>,
    pub torque_muscle: Vec<f64>,
    pub torque_postural: Vec<f64>,
    pub torque_impedance: Vec<f64>,
    pub torque_intrinsic: Vec<f64>,
    pub torque_tone: Vec<f64>,
    pub torque_resistance: Vec<f64>,
    pub force_chair: Vec<f64>,
    pub force_floor: Vec<f64>,
    pub com: Vec<f64>,
    /// The floor's CoP relative to the ankle (m; NaN where the floor pulls), foot.rs.
    pub cop_x: Vec<f64>,
    /// The ankle torque the floor could not react (`foot.cop_limit`), N·m.
    pub torque_foot: Vec<f64>,
}

impl Trajectory {
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Every recorded column, in the struct's order (what a fingerprint hashes).
    pub fn columns(&self) -> [&Vec<f64>; 19] {
        [
            &self.t,
            &self.q,
            &self.qd,
            &self.qdd,
            &self.reference_q,
            &self.reference_qd,
            &self.synergy_activation,
            &self.activation,
            &self.torque_muscle,
            &self.torque_postural,
            &self.torque_impedance,
            &self.torque_intrinsic,
            &self.torque_tone,
            &self.torque_resistance,
            &self.force_chair,
            &self.force_floor,
            &self.com,
            &self.cop_x,
            &self.torque_foot,
        ]
    }
    fn push(&mut self, t: f64, x: &State, o: &Outputs, floor: Vec2, com: Vec2, cop_x: f64) {
        self.t.push(t);
        self.q.extend_from_slice(part(x, 0).as_slice());
        self.qd.extend_from_slice(part(x, 1).as_slice());
        self.qdd.extend_from_slice(o.qdd.as_slice());
        self.reference_q.extend_from_slice(o.q_ref.as_slice());
        self.reference_qd.extend_from_slice(o.qd_ref.as_slice());
        self.synergy_activation.extend_from_slice(&o.synergy_signals);
        self.activation.extend_from_slice(o.activation.as_slice());
        self.torque_muscle.extend_from_slice(o.torque_muscle.as_slice());
        self.torque_postural.extend_from_slice(o.torque_postural.as_slice());
        self.torque_impedance.extend_from_slice(o.torque_impedance.as_slice());
        self.torque_intrinsic.extend_from_slice(o.torque_intrinsic.as_slice());
        self.torque_tone.extend_from_slice(o.torque_tone.as_slice());
        self.torque_resistance.extend_from_slice(o.torque_resistance.as_slice());
        self.force_chair.extend_from_slice(o.force_chair.as_slice());
        self.force_floor.extend_from_slice(floor.as_slice());
        self.com.extend_from_slice(com.as_slice());
        self.cop_x.push(cop_x);
        self.torque_foot.push(o.torque_foot);
    }
}

#[derive(Debug, Clone)]
pub struct SimResult {
    pub outcome: Outcome,
    pub trajectory: Option<Trajectory>,
}

/// Ground reaction on the fixed feet (what a force plate under them reads): the ankle
/// constraint force (the Lagrange multiplier of docs/model.md §2) plus the feet's weight,
/// computed with the step's accelerations (`foot::floor_reaction`).
pub fn floor_force(_e: &Engine, o: &Outputs) -> Vec2 {
    o.force_floor
}

/// The lowest point of the moving body (knee, hip, lumbar, head top; the segments are straight
/// between them and the ankle is fixed) and whether the lumbar point or the head top is inside
/// the chair, the block under the seat (the hip has the seat's contact down to
/// `outcome.seat_depth_limit_m` under its surface, the knee the front face's): the test for a
/// body that has fallen onto, or into, something the model has no contact for.
pub fn body_clearance(e: &Engine, o: &Outputs) -> (f64, bool) {
    let k = &o.kin;
    let l = &e.chain.length;
    let c = &e.model.chair;
    let hip_floor = c.height_m - e.model.outcome.seat_depth_limit_m;
    let mut p = e.chain.ankle;
    let (mut lowest, mut in_chair) = (f64::INFINITY, false);
    for a in 0..4 {
        p += Vec2::new(l[a] * k.sin[a], l[a] * k.cos[a]);
        lowest = lowest.min(p.y);
        // The knee has the chair front's contact (chair.rs), the hip the seat's while it is on
        // the seat, not deep inside the block (a hip back in the span from behind).
        let below = if a == 1 { hip_floor } else { c.height_m };
        in_chair |= c.enabled && a >= 1 && p.x >= c.seat_x_min_m && p.x <= c.seat_x_max_m && p.y < below;
    }
    (lowest, in_chair)
}

/// How far the joint furthest outside its range (eq. (2)'s θ_lo … θ_hi) is beyond it, rad; 0
/// inside every range.
pub fn range_excursion(r: &Resistance, q: &Vec4) -> f64 {
    let (lo, hi) = (r.range_lo_rad.arr(), r.range_hi_rad.arr());
    (0..4).fold(0.0, |a: f64, j| a.max(lo[j] - q[j]).max(q[j] - hi[j]))
}

/// The CoM tested against the criteria: the moving segments' or the whole body's.
pub fn criteria_com(e: &Engine, com_moving: Vec2) -> Vec2 {
    match e.model.outcome.com {
        ComBody::MovingSegments => com_moving,
        ComBody::WholeBody => {
            let b = &e.model.body;
            let mf = b.feet_mass_kg;
            let feet = e.chain.ankle + Vec2::new(b.feet_com_x_m, b.feet_com_y_m);
            (com_moving * e.chain.mass_total_kg + feet * mf) / (e.chain.mass_total_kg + mf)
        }
    }
}

pub fn initial_state(m: &Model) -> State {
    let mut x = State::zeros();
    let q = m.initial.q_rad.arr();
    let qd = m.initial.qd_radps.arr();
    for k in 0..4 {
        x[k] = q[k];
        x[4 + k] = qd[k];
        x[16 + k] = q[k]; // θ_slow starts at the initial posture
    }
    // The short-range-stiffness bonds of a muscle held still (seated) are all formed.
    for i in 0..N_MUSCLES {
        x[BOND_AT + i] = 1.0;
    }
    x
}

/// The time from which no input of the run changes with time (the still stop's condition,
/// `Tracker::still`): the end of every synergy's drive (its pattern's end plus its onset shift,
/// eq. 16), of the reference motion, and of a push (`perturbation`).
fn inputs_constant_from(m: &Model, reference_end_s: f64) -> f64 {
    let drive_end = m.synergies.iter().map(synergy::signal_end_s).fold(f64::NEG_INFINITY, f64::max);
    let p = &m.perturbation;
    let push_end = if p.force_x_n != 0.0 { p.start_s + p.duration_s } else { f64::NEG_INFINITY };
    drive_end.max(reference_end_s).max(push_end)
}

/// Run the model for `duration_s` (the model's `simulation.duration_s` if None).
///
/// The whole loop runs in the widest build the CPU has (`Isa::best`: AVX-512 or AVX2; the RK4
/// state arithmetic then vectorises too); bitwise the same as the portable build, as for
/// `forward::derivative`.
pub fn simulate(e: &Engine, duration_s: Option<f64>, record: bool) -> SimResult {
    simulate_on(Isa::best(), e, duration_s, record)
}

/// `simulate` in the build `isa` (loop and derivative), or the portable one where this CPU
/// lacks it: for the test that every build gives the same bits, and for benchmarks.
pub fn simulate_on(isa: Isa, e: &Engine, duration_s: Option<f64>, record: bool) -> SimResult {
    match isa.or_portable() {
        // SAFETY: the CPU supports the build (`or_portable` checked it).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { simulate_avx512(e, duration_s, record) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { simulate_avx2(e, duration_s, record) },
        _ => simulate_body(Isa::Portable, e, duration_s, record),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn simulate_avx2(e: &Engine, duration_s: Option<f64>, record: bool) -> SimResult {
    simulate_body(Isa::Avx2, e, duration_s, record)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2")]
unsafe fn simulate_avx512(e: &Engine, duration_s: Option<f64>, record: bool) -> SimResult {
    simulate_body(Isa::Avx512, e, duration_s, record)
}

/// Push the error x̂ − x at t into the delay line; x̂(t) taken from `known` when it holds the time
/// inputs of this very t (the last RK4 stage's, at t_prev + h, when that equals t0 + n h: the
/// same sample). A function for the reason `observe` is one.
#[inline(always)]
fn push_error(motion: &Reference, delay: &mut DelayLine, t: f64, x: &State, known: Option<&Outputs>) {
    let (qr, qdr) = match known {
        Some(o) if o.time_inputs_s == Some(t) => (o.q_ref, o.qd_ref),
        _ => reference::sample(motion, t),
    };
    delay.push(qr - part(x, 0), qdr - part(x, 1));
}

/// Feed one evaluated step to the outcome tracker and, when recording, to the trajectory.
///
/// A function, not a closure in `simulate_body`: a closure is compiled for the target features
/// of the function it is written in (baseline SSE2), so it stayed an out-of-line call from the
/// AVX2 run loop; this inlines into it (the same bits: no FMA is enabled).
#[inline(always)]
fn observe(e: &Engine, reference_end_s: f64, t: f64, x: &State, o: &Outputs, tracker: &mut Tracker, traj: &mut Option<Trajectory>) {
    let m = &e.model;
    let com = criteria_com(e, o.kin.com);
    let act_sq: f64 = (0..N_MUSCLES).map(|i| o.activation[i] * o.activation[i]).sum();
    tracker.push(&Sample {
        t,
        com,
        hip_y: o.kin.hip.y,
        chair_fy: o.force_chair.y,
        torque_muscle: o.torque_muscle,
        torque_postural: o.torque_postural,
        torque_impedance: o.torque_impedance,
        torque_intrinsic: o.torque_intrinsic,
        torque_tone: o.torque_tone,
        qd: part(x, 1),
        q_err: o.q_ref - part(x, 0),
        in_reference: t <= reference_end_s,
        activation_sq_sum: act_sq,
        activation_max: o.activation.max(),
        body_clearance: body_clearance(e, o),
        postural_clipped: o.postural_clipped.iter().any(|c| *c),
        floor_fy: o.force_floor.y,
        feet_stand: m.foot.cop_limit,
        cop_off_foot: !foot::on_foot(&e.foot, o.torque_ankle + o.torque_foot, o.force_floor),
        torque_foot: o.torque_foot,
        chair_face_fx: knee_contact_torques(&m.chair, &e.chain, &o.kin).1,
        knee_face_depth_m: knee_face_depth(&m.chair, &e.chain, &o.kin),
        knee_chair_depth_m: knee_chair_depth(&m.chair, &e.chain, &o.kin),
        range_excursion_rad: range_excursion(&m.resistance, &part(x, 0)),
    });
    if let Some(tr) = traj.as_mut() {
        tr.push(t, x, o, floor_force(e, o), o.kin.com, foot::cop_x(&e.foot, o.torque_ankle + o.torque_foot, o.force_floor));
    }
}

#[inline(always)]
fn simulate_body(isa: Isa, e: &Engine, duration_s: Option<f64>, record: bool) -> SimResult {
    let m = &e.model;
    let h = m.simulation.dt_s;
    let duration = duration_s.unwrap_or(m.simulation.duration_s);
    let steps = (duration / h).round() as usize;
    let mut x = initial_state(m);
    let t0 = 0.0;
    let mut ctl = Control::new(DelayLine::for_delay(t0, h, m.postural.delay_s));
    push_error(&m.reference, &mut ctl.delay, t0, &x, None);
    let mut stance_memory = e.stance.as_ref().map(StanceMemory::new);

    let mut tracker = Tracker::new(m.outcome, m.chair.height_m);
    let mut traj = record.then(|| Trajectory { n_synergies: m.synergies.len(), ..Default::default() });
    let mut out = Outputs { synergy_signals: vec![0.0; m.synergies.len()], ..Default::default() };
    let mut mid = out.clone();
    let mut end = out.clone();
    let runaway = m.outcome.runaway_speed_radps;
    let reference_end_s = m.reference.t0_s + (m.reference.q_rad.len() - 1) as f64 * m.reference.dt_s;
    let inputs_constant_from_s = inputs_constant_from(m, reference_end_s);

    // Without short-circuits (a fold of `&`), so that the test of the 44 values vectorises.
    let valid = |x: &State| {
        x.as_slice().iter().fold(true, |ok, v| ok & v.is_finite()) & x.as_slice()[4..8].iter().fold(true, |ok, v| ok & (v.abs() <= runaway))
    };
    let mut t = t0;
    let mut n = 0;
    loop {
        if !valid(&x) {
            tracker.mark_diverged();
            break;
        }
        let engaged = t >= ctl.stance.engaged_s;
        if let (Some(d), Some(mem)) = (&e.stance, stance_memory.as_mut()) {
            // The stance stage measures every step (its prediction needs the history before
            // it engages) and commands once engaged.
            mem.record_state(d, &part(&x, 0), &part(&x, 1));
            if d.srs_in_model {
                let stretch = Vec12::from_fn(|i, _| x[STRETCH_AT + i]);
                let bond = Vec12::from_fn(|i, _| x[BOND_AT + i]);
                mem.record_srs(&stretch, &bond);
            }
            if engaged {
                (ctl.stance.torque, ctl.stance.clipped, ctl.stance.tone) = mem.command_with(d, m, &e.chain, &e.muscles, &e.srs);
            }
        }
        if n == steps {
            // The final state: evaluate once more for its outputs.
            if dispatch(isa, e, &ctl, t, &x, &mut out, TimeInputs::ReuseAtSameTime, Fill::All).is_some() {
                observe(e, reference_end_s, t, &x, &out, &mut tracker, &mut traj);
            } else {
                tracker.mark_diverged();
            }
            break;
        }
        // Stage 0 (t) into `out` (recorded), stages 1–2 (t + h/2) into `mid`, stage 3 (t + h)
        // into `end`, whose time-only inputs the next step's stage 0 reuses (after the swap).
        // Only stage 0's outputs are read (observed, recorded); the others keep their time inputs.
        let next = rk4_step(t, &x, h, |s, ts, xs| {
            let (o, fill) = match s {
                0 => (&mut out, Fill::All),
                1 | 2 => (&mut mid, Fill::TimeInputsOnly),
                _ => (&mut end, Fill::TimeInputsOnly),
            };
            dispatch(isa, e, &ctl, ts, xs, o, TimeInputs::ReuseAtSameTime, fill)
        });
        match next {
            Some(xn) => {
                observe(e, reference_end_s, t, &x, &out, &mut tracker, &mut traj);
                if let (Some(d), Some(mem)) = (&e.stance, stance_memory.as_mut()) {
                    mem.record_input(d, &out.torque_postural, &out.activation);
                }
                n += 1;
                t = t0 + n as f64 * h;
                x = xn;
                push_error(&m.reference, &mut ctl.delay, t, &x, Some(&end));
                std::mem::swap(&mut out, &mut end);
                let engage_after = tracker.success_time().map(|s| s + m.stance.engage_delay_s);
                if e.stance.is_some() && ctl.stance.engaged_s.is_infinite() && engage_after.is_some_and(|a| t >= a) {
                    // Stance engages at the first step after the CoM reached η over the feet
                    // (plus `stance.engage_delay_s`).
                    ctl.stance.engaged_s = t;
                    tracker.mark_stance_engaged(t);
                }
                if m.outcome.stop_at_body_contact && tracker.body_down() {
                    // A fallen body: some point at the floor or inside the chair (contact
                    // the model does not simulate). The run ends here, the time recorded.
                    tracker.mark_stop(StopReason::BodyContact);
                    break;
                }
                if m.outcome.stop_at_feet_off_floor && tracker.feet_off_floor() {
                    // The feet would leave the floor as the body goes over their edge: a fall the
                    // pinned ankle cannot follow (outcome.rs). The run ends here, the time recorded.
                    tracker.mark_stop(StopReason::FeetOffFloor);
                    break;
                }
                if m.outcome.stop_at_fallen_onto_chair && tracker.fallen_onto_chair() {
                    // A decided fall lands against the chair (outcome.rs): contact the face's
                    // law is not built for. The run ends here, the time recorded.
                    tracker.mark_stop(StopReason::FallenOntoChair);
                    break;
                }
                if m.outcome.early_stop && tracker.settled() {
                    tracker.mark_stop(StopReason::LaterFall);
                    break;
                }
                if let Some(why) = tracker.decided(&m.outcome) {
                    tracker.mark_stop(why);
                    break;
                }
                if m.outcome.stop_when_still && tracker.still(inputs_constant_from_s) {
                    tracker.mark_stop(StopReason::Still);
                    break;
                }
            }
            None => {
                tracker.mark_diverged();
                break;
            }
        }
    }
    SimResult { outcome: tracker.finish(), trajectory: traj }
}
