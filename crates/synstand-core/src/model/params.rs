//! The parameter registry: every numeric parameter's dotted path, unit and allowed range
//! ([`Model::params`]), the 0/1 switches and the text choices, with their getters and setters.

use super::types::*;
use super::validate::{check_range, range_text};
use crate::error::{ModelError, Result};
use serde::Serialize;

/// One numeric parameter: its dotted path, value, unit and allowed closed range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamInfo {
    pub path: String,
    pub value: f64,
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
}

/// The boolean switches, addressable as 0/1 (so that sweeps can toggle them): the one list,
/// exported to Python as `synstand._core.SWITCH_PATHS`.
pub const SWITCH_PATHS: [&str; 21] = [
    "chair.enabled",
    "postural.enabled",
    "postural.anti_windup",
    "outcome.early_stop",
    "outcome.stop_at_body_contact",
    "intrinsic.enabled",
    "stance.enabled",
    "stance.predictive",
    "stance.tone_follows_posture",
    "stance.handover",
    "outcome.stop_at_unrecoverable_exit",
    "outcome.stays_up_needed",
    "postural.inertia_gains",
    "chair.static_friction",
    "foot.cop_limit",
    "stance.foot_in_model",
    "stance.srs_in_model",
    "stance.nonlinear_advance",
    "outcome.stop_when_still",
    "outcome.stop_at_feet_off_floor",
    "outcome.stop_at_fallen_onto_chair",
];

/// A parameter value of any kind: a number, a boolean switch or a text choice.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Number(f64),
    Bool(bool),
    Choice(String),
}

type Visitor<'a> = dyn FnMut(&str, &mut f64, &'static str, f64, f64) + 'a;

fn visit_joints(prefix: &str, v: &mut PerJoint, unit: &'static str, lo: f64, hi: f64, f: &mut Visitor) {
    for (name, x) in JOINT_NAMES.iter().zip(v.fields_mut()) {
        f(&format!("{prefix}.{name}"), x, unit, lo, hi);
    }
}

impl Model {
    /// Visit every numeric parameter with its path, unit and allowed range. The single list
    /// behind `params`, `set_param` and validation.
    pub(super) fn visit(&mut self, f: &mut Visitor) {
        let s = &mut self.simulation;
        f("simulation.dt_s", &mut s.dt_s, "s", 1e-5, 0.01);
        f("simulation.duration_s", &mut s.duration_s, "s", 1e-3, 120.0);

        let b = &mut self.body;
        f("body.gravity_mps2", &mut b.gravity_mps2, "m/s^2", 0.0, 30.0);
        f("body.ankle_x_m", &mut b.ankle_x_m, "m", -1.0, 1.0);
        f("body.ankle_height_m", &mut b.ankle_height_m, "m", 0.0, 0.5);
        f("body.feet_mass_kg", &mut b.feet_mass_kg, "kg", 0.0, 20.0);
        f("body.feet_com_x_m", &mut b.feet_com_x_m, "m", -0.5, 0.5);
        f("body.feet_com_y_m", &mut b.feet_com_y_m, "m", -0.5, 0.5);

        for (name, seg) in SEGMENT_NAMES.iter().zip(self.segments.arr_mut()) {
            f(&format!("segments.{name}.length_m"), &mut seg.length_m, "m", 0.01, 2.0);
            f(&format!("segments.{name}.mass_kg"), &mut seg.mass_kg, "kg", 0.01, 300.0);
            f(&format!("segments.{name}.com_from_distal_m"), &mut seg.com_from_distal_m, "m", 0.0, 2.0);
            f(&format!("segments.{name}.inertia_kgm2"), &mut seg.inertia_kgm2, "kg*m^2", 1e-5, 100.0);
        }

        for (name, mu) in MUSCLE_NAMES.iter().zip(self.muscles.iter_mut()) {
            f(&format!("muscles.{name}.f_max_n"), &mut mu.f_max_n, "N", 0.0, 1e5);
            f(&format!("muscles.{name}.l_opt_m"), &mut mu.l_opt_m, "m", 1e-3, 2.0);
            f(&format!("muscles.{name}.l_slack_m"), &mut mu.l_slack_m, "m", 0.0, 2.0);
            visit_joints(&format!("muscles.{name}.moment_arm_m"), &mut mu.moment_arm_m, "m", -0.3, 0.3, f);
        }

        let ml = &mut self.muscle_law;
        f("muscle_law.length_width", &mut ml.length_width, "1", 0.01, 10.0);
        f("muscle_law.velocity_scale", &mut ml.velocity_scale, "1/s per l_ref", 0.01, 1000.0);
        f("muscle_law.strength_scale", &mut ml.strength_scale, "1", 0.0, 10.0);
        visit_joints("muscle_law.reference_posture_rad", &mut ml.reference_posture_rad, "rad", -3.2, 3.2, f);

        let r = &mut self.resistance;
        f("resistance.limit_stiffness_nm", &mut r.limit_stiffness_nm, "N*m", 0.0, 1e4);
        f("resistance.limit_exponent_per_rad", &mut r.limit_exponent_per_rad, "1/rad", 0.0, 200.0);
        visit_joints("resistance.range_lo_rad", &mut r.range_lo_rad, "rad", -3.2, 3.2, f);
        visit_joints("resistance.range_hi_rad", &mut r.range_hi_rad, "rad", -3.2, 3.2, f);
        visit_joints("resistance.damping_nms_per_rad", &mut r.damping_nms_per_rad, "N*m*s/rad", 0.0, 1e4, f);
        f("resistance.trunk_dead_band_radps", &mut r.trunk_dead_band_radps, "rad/s", 0.0, 10.0);

        let c = &mut self.chair;
        f("chair.height_m", &mut c.height_m, "m", 0.1, 1.5);
        f("chair.stiffness_npm", &mut c.stiffness_npm, "N/m", 0.0, 1e7);
        f("chair.damping_nspm", &mut c.damping_nspm, "N*s/m", 0.0, 1e6);
        f("chair.horizontal_damping_nspm", &mut c.horizontal_damping_nspm, "N*s/m", 0.0, 1e6);
        f("chair.friction_coefficient", &mut c.friction_coefficient, "1", 0.0, 10.0);
        f("chair.friction_transition_mps", &mut c.friction_transition_mps, "m/s", 1e-4, 1.0);
        f("chair.seat_x_min_m", &mut c.seat_x_min_m, "m", -3.0, 3.0);
        f("chair.seat_x_max_m", &mut c.seat_x_max_m, "m", -3.0, 3.0);
        f("chair.face_stiffness_npm", &mut c.face_stiffness_npm, "N/m", 0.0, 1e7);
        f("chair.face_damping_nspm", &mut c.face_damping_nspm, "N*s/m", 0.0, 1e6);
        f("chair.face_frame_stiffness_npm", &mut c.face_frame_stiffness_npm, "N/m", 0.0, 1e8);
        f("chair.face_padding_m", &mut c.face_padding_m, "m", 0.0, 0.1);
        let ft = &mut self.foot;
        f("foot.heel_x_m", &mut ft.heel_x_m, "m", -0.5, 0.0);
        f("foot.toe_x_m", &mut ft.toe_x_m, "m", 0.0, 0.5);

        let p = &mut self.postural;
        f("postural.delay_s", &mut p.delay_s, "s", 0.0, 1.0);
        visit_joints("postural.kp_nm_per_rad", &mut p.kp_nm_per_rad, "N*m/rad", 0.0, 1e6, f);
        visit_joints("postural.ki_nm_per_rad_s", &mut p.ki_nm_per_rad_s, "N*m/(rad*s)", 0.0, 1e7, f);
        visit_joints("postural.kd_nms_per_rad", &mut p.kd_nms_per_rad, "N*m*s/rad", 0.0, 1e5, f);
        f("postural.torque_min_nm", &mut p.torque_min_nm, "N*m", -1e5, 0.0);
        f("postural.torque_max_nm", &mut p.torque_max_nm, "N*m", 0.0, 1e5);
        f("postural.derivative_filter_hz", &mut p.derivative_filter_hz, "Hz", 0.0, 1000.0);
        f("postural.crossover_radps", &mut p.crossover_radps, "rad/s", 0.0, 100.0);
        f("postural.lead_deg", &mut p.lead_deg, "deg", 0.0, 90.0);
        visit_joints("postural.design_posture_rad", &mut p.design_posture_rad, "rad", -3.2, 3.2, f);
        f("postural.coupled_gain_scale", &mut p.coupled_gain_scale, "1", 0.0, 100.0);

        let im = &mut self.impedance;
        visit_joints("impedance.stiffness_nm_per_rad", &mut im.stiffness_nm_per_rad, "N*m/rad", 0.0, 1e5, f);
        visit_joints("impedance.damping_nms_per_rad", &mut im.damping_nms_per_rad, "N*m*s/rad", 0.0, 1e4, f);
        f("impedance.posture_time_constant_s", &mut im.posture_time_constant_s, "s", 1e-3, 100.0);

        let sr = &mut self.intrinsic;
        f("intrinsic.stiffness_per_force_over_l_opt", &mut sr.stiffness_per_force_over_l_opt, "1 (F/l_opt)", 0.0, 1000.0);
        f("intrinsic.elastic_limit_per_l_opt", &mut sr.elastic_limit_per_l_opt, "1 (l_opt)", 0.0, 0.5);
        f("intrinsic.yield_time_constant_s", &mut sr.yield_time_constant_s, "s", 1e-3, 10.0);
        f("intrinsic.bond_recovery_time_constant_s", &mut sr.bond_recovery_time_constant_s, "s (0: no history)", 0.0, 100.0);

        let st = &mut self.stance;
        f("stance.tone_fraction", &mut st.tone_fraction, "1", 0.0, 2.0);
        f("stance.tone_time_constant_s", &mut st.tone_time_constant_s, "s", 1e-3, 10.0);
        f("stance.angle_scale_rad", &mut st.angle_scale_rad, "rad", 1e-4, 10.0);
        f("stance.velocity_scale_radps", &mut st.velocity_scale_radps, "rad/s", 1e-4, 100.0);
        f("stance.torque_scale_nm", &mut st.torque_scale_nm, "N*m", 1e-3, 1e5);
        f("stance.com_scale_m", &mut st.com_scale_m, "m", 1e-4, 100.0);
        f("stance.com_velocity_scale_mps", &mut st.com_velocity_scale_mps, "m/s", 1e-4, 100.0);
        f("stance.torque_limit_nm", &mut st.torque_limit_nm, "N*m", 0.0, 1e5);
        f("stance.nonlinear_every_steps", &mut st.nonlinear_every_steps, "steps", 0.0, 1000.0);
        f("stance.nonlinear_step_steps", &mut st.nonlinear_step_steps, "steps", 0.0, 1000.0);
        f("stance.engage_delay_s", &mut st.engage_delay_s, "s", 0.0, 10.0);
        f("stance.feedback_ramp_time_constant_s", &mut st.feedback_ramp_time_constant_s, "s", 0.0, 10.0);

        let pu = &mut self.perturbation;
        f("perturbation.force_x_n", &mut pu.force_x_n, "N", -1e4, 1e4);
        f("perturbation.start_s", &mut pu.start_s, "s", 0.0, 120.0);
        f("perturbation.duration_s", &mut pu.duration_s, "s", 0.0, 10.0);

        for (j, syn) in self.synergies.iter_mut().enumerate() {
            let k = j + 1; // synergies are numbered from 1, as in the paper
            f(&format!("synergy.{k}.onset_shift_s"), &mut syn.onset_shift_s, "s", -5.0, 5.0);
            f(&format!("synergy.{k}.amplitude_scale"), &mut syn.amplitude_scale, "1", 0.0, 10.0);
            for (name, w) in MUSCLE_NAMES.iter().zip(syn.weights.iter_mut()) {
                f(&format!("synergy.{k}.weight.{name}"), w, "1", 0.0, 10.0);
            }
            if let TemporalPattern::Trapezoid(tr) = &mut syn.pattern {
                f(&format!("synergy.{k}.onset_s"), &mut tr.onset_s, "s", -10.0, 100.0);
                f(&format!("synergy.{k}.rise_end_s"), &mut tr.rise_end_s, "s", -10.0, 100.0);
                f(&format!("synergy.{k}.plateau_end_s"), &mut tr.plateau_end_s, "s", -10.0, 100.0);
                f(&format!("synergy.{k}.offset_s"), &mut tr.offset_s, "s", -10.0, 100.0);
                f(&format!("synergy.{k}.amplitude"), &mut tr.amplitude, "1", 0.0, 10.0);
            }
        }

        visit_joints("initial.q_rad", &mut self.initial.q_rad, "rad", -3.2, 3.2, f);
        visit_joints("initial.qd_radps", &mut self.initial.qd_radps, "rad/s", -50.0, 50.0, f);

        let o = &mut self.outcome;
        f("outcome.support_x_min_m", &mut o.support_x_min_m, "m", -2.0, 2.0);
        f("outcome.support_x_max_m", &mut o.support_x_max_m, "m", -2.0, 2.0);
        f("outcome.height_threshold_m", &mut o.height_threshold_m, "m", 0.0, 3.0);
        f("outcome.strategy_threshold_x_m", &mut o.strategy_threshold_x_m, "m", -2.0, 2.0);
        f("outcome.hip_clearance_m", &mut o.hip_clearance_m, "m", 0.0, 1.0);
        f("outcome.collapse_height_m", &mut o.collapse_height_m, "m", 0.0, 3.0);
        f("outcome.runaway_speed_radps", &mut o.runaway_speed_radps, "rad/s", 1.0, 1e4);
        f("outcome.seat_depth_limit_m", &mut o.seat_depth_limit_m, "m", 0.01, 1.0);
        f("outcome.still_speed_radps", &mut o.still_speed_radps, "rad/s", 1e-6, 1.0);
        f("outcome.still_hold_s", &mut o.still_hold_s, "s", 0.01, 10.0);
    }

    /// Every numeric parameter with value, unit and allowed range, in a fixed order.
    pub fn params(&self) -> Vec<ParamInfo> {
        let mut out = Vec::new();
        let mut m = self.clone();
        m.visit(&mut |path, x, unit, min, max| out.push(ParamInfo { path: path.to_string(), value: *x, unit, min, max }));
        out
    }

    pub fn get_param(&self, path: &str) -> Result<f64> {
        if let Some(v) = self.get_switch(path) {
            return Ok(v);
        }
        self.params().into_iter().find(|p| p.path == path).map(|p| p.value).ok_or_else(|| self.unknown(path))
    }

    /// Set one numeric parameter (or a 0/1 switch) by dotted path. Checks the value's range;
    /// cross-field consistency is checked by [`Model::validate`], which
    /// [`Model::with_changes`] runs for you after a batch of sets (a single set may pass
    /// through an inconsistent state, e.g. moving `chair.seat_x_min_m` before `_max_m`).
    pub fn set_param(&mut self, path: &str, value: f64) -> Result<()> {
        if self.set_switch(path, value)? {
            return Ok(());
        }
        let mut found: Option<Result<()>> = None;
        self.visit(&mut |p, x, unit, min, max| {
            if found.is_none() && p == path {
                found = Some(check_range(p, value, min, max, unit).map(|_| *x = value));
            }
        });
        match found {
            Some(r) => r,
            None => Err(self.unknown(path)),
        }
    }

    /// The boolean switches in [`SWITCH_PATHS`] order, each with its field.
    fn switches(&mut self) -> [(&'static str, &mut bool); SWITCH_PATHS.len()] {
        let [a, b, c, d, e, f, g, h, i, j, k, l, n, o, p, r, u, v, w, x, y] = SWITCH_PATHS;
        [
            (a, &mut self.chair.enabled),
            (b, &mut self.postural.enabled),
            (c, &mut self.postural.anti_windup),
            (d, &mut self.outcome.early_stop),
            (e, &mut self.outcome.stop_at_body_contact),
            (f, &mut self.intrinsic.enabled),
            (g, &mut self.stance.enabled),
            (h, &mut self.stance.predictive),
            (i, &mut self.stance.tone_follows_posture),
            (j, &mut self.stance.handover),
            (k, &mut self.outcome.stop_at_unrecoverable_exit),
            (l, &mut self.outcome.stays_up_needed),
            (n, &mut self.postural.inertia_gains),
            (o, &mut self.chair.static_friction),
            (p, &mut self.foot.cop_limit),
            (r, &mut self.stance.foot_in_model),
            (u, &mut self.stance.srs_in_model),
            (v, &mut self.stance.nonlinear_advance),
            (w, &mut self.outcome.stop_when_still),
            (x, &mut self.outcome.stop_at_feet_off_floor),
            (y, &mut self.outcome.stop_at_fallen_onto_chair),
        ]
    }

    fn get_switch(&self, path: &str) -> Option<f64> {
        let mut m = self.clone();
        let r = m.switches().into_iter().find(|(p, _)| *p == path).map(|(_, b)| if *b { 1.0 } else { 0.0 });
        r
    }

    fn set_switch(&mut self, path: &str, value: f64) -> Result<bool> {
        for (p, b) in self.switches() {
            if p == path {
                if value == 0.0 || value == 1.0 {
                    *b = value == 1.0;
                    return Ok(true);
                }
                return Err(ModelError::OutOfRange { key: path.into(), value, allowed: "0 (false) or 1 (true)".into() });
            }
        }
        Ok(false)
    }

    /// Set a number, a switch (0/1 or a bool) or a text choice by dotted path (range-checked,
    /// as [`Model::set_param`] and [`Model::set_choice`]). A bool sets a switch only.
    pub fn set_value(&mut self, path: &str, value: &ParamValue) -> Result<()> {
        match value {
            ParamValue::Number(x) => self.set_param(path, *x),
            ParamValue::Bool(b) => {
                // A boolean sets a switch only: `true` is not the number 1 for a numeric parameter.
                if SWITCH_PATHS.contains(&path) {
                    return self.set_param(path, if *b { 1.0 } else { 0.0 });
                }
                match self.params().into_iter().find(|p| p.path == path) {
                    Some(p) => Err(ModelError::invalid(
                        path,
                        format!("{b} is a boolean, not a number: allowed a number in {}", range_text(p.min, p.max, p.unit)),
                    )),
                    None => Err(self.unknown(path)),
                }
            }
            ParamValue::Choice(c) => self.set_choice(path, c),
        }
    }

    /// A copy with a batch of changes applied in order, then validated as a whole: the
    /// validating setter (no need to call [`Model::validate`] by hand). The first error wins.
    pub fn with_changes<'a>(&self, changes: impl IntoIterator<Item = (&'a str, ParamValue)>) -> Result<Model> {
        let mut m = self.clone();
        for (path, value) in changes {
            m.set_value(path, &value)?;
        }
        m.validate()?;
        Ok(m)
    }

    /// Set a named variant (string-valued key): `impedance.form`, `muscle_law.passive_law`,
    /// `muscle_law.velocity_reference`, `outcome.lift_off`, `outcome.com`.
    pub fn set_choice(&mut self, path: &str, value: &str) -> Result<()> {
        fn pick<T: Copy>(path: &str, value: &str, options: &[(&str, T)]) -> Result<T> {
            options.iter().find(|(n, _)| *n == value).map(|(_, v)| *v).ok_or_else(|| ModelError::Invalid {
                key: path.into(),
                message: format!(
                    "'{value}' is not allowed: one of {}",
                    options.iter().map(|(n, _)| format!("'{n}'")).collect::<Vec<_>>().join(", ")
                ),
            })
        }
        match path {
            "impedance.form" => {
                self.impedance.form = pick(
                    path,
                    value,
                    &[("none", ImpedanceForm::None), ("own_posture", ImpedanceForm::OwnPosture), ("reference", ImpedanceForm::Reference)],
                )?
            }
            "muscle_law.passive_law" => {
                self.muscle_law.passive_law =
                    pick(path, value, &[("continuous", PassiveLaw::Continuous), ("paper_scan", PassiveLaw::PaperScan)])?
            }
            "muscle_law.velocity_reference" => {
                self.muscle_law.velocity_reference =
                    pick(path, value, &[("unit", VelocityReference::Unit), ("fibre", VelocityReference::Fibre)])?
            }
            "outcome.lift_off" => {
                self.outcome.lift_off = pick(path, value, &[("seat_off", LiftOff::SeatOff), ("hip_clearance", LiftOff::HipClearance)])?
            }
            "outcome.com" => {
                self.outcome.com = pick(path, value, &[("moving_segments", ComBody::MovingSegments), ("whole_body", ComBody::WholeBody)])?
            }
            _ => {
                return Err(ModelError::UnknownKey {
                    key: path.into(),
                    hint: " (text-valued keys: impedance.form, muscle_law.passive_law, muscle_law.velocity_reference, outcome.lift_off, outcome.com)".into(),
                })
            }
        }
        Ok(())
    }

    pub fn choices(&self) -> Vec<(&'static str, String)> {
        fn name<T: Serialize>(v: &T) -> String {
            toml::Value::try_from(v).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default()
        }
        vec![
            ("impedance.form", name(&self.impedance.form)),
            ("muscle_law.passive_law", name(&self.muscle_law.passive_law)),
            ("muscle_law.velocity_reference", name(&self.muscle_law.velocity_reference)),
            ("outcome.lift_off", name(&self.outcome.lift_off)),
            ("outcome.com", name(&self.outcome.com)),
        ]
    }

    fn unknown(&self, path: &str) -> ModelError {
        let params = self.params();
        // Suggest the parameters that share the longest prefix with the unknown path.
        let head = path.rsplit_once('.').map(|(h, _)| h).unwrap_or(path);
        let near: Vec<String> = params.iter().filter(|p| p.path.starts_with(head)).take(6).map(|p| p.path.clone()).collect();
        let hint = if near.is_empty() {
            if let Some(k) = path.strip_prefix("synergy.").and_then(|r| r.split('.').next()) {
                format!(" (the model has synergies 1..={}, not {k})", self.synergies.len())
            } else {
                " (`synstand params` lists every parameter)".to_string()
            }
        } else {
            format!(" (did you mean one of: {})", near.join(", "))
        };
        ModelError::UnknownKey { key: path.into(), hint }
    }
}
