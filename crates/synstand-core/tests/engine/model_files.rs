//! Model files: the default loads and validates; every parameter is addressable and round
//! trips; bad files are rejected with messages that name the key, the value and the range.

use crate::common;

use crate::common::{load_text, repo_reader, with_line};
use std::collections::HashSet;
use synstand_core::error::ModelError;
use synstand_core::load::{sha256_hex, DEFAULT_MODEL_TOML};
use synstand_core::model::Model;

fn err_of(text: &str) -> ModelError {
    match load_text(text) {
        Ok(_) => panic!("the modified model was accepted"),
        Err(e) => e,
    }
}

fn assert_msg(e: &ModelError, parts: &[&str]) {
    let s = e.to_string();
    for p in parts {
        assert!(s.contains(p), "message {s:?} lacks {p:?}");
    }
}

#[test]
fn default_model_loads_and_validates() {
    let m = Model::default();
    m.validate().unwrap();
    assert!(!m.synergies.is_empty());
    // The embedded default is the repository file.
    let from_file = Model::from_toml_file(&common::models_dir().join("default.toml")).unwrap();
    assert_eq!(from_file.params(), m.params());
    assert_eq!(from_file.choices(), m.choices());
    assert_eq!(from_file.reference, m.reference);
    assert_eq!(from_file.synergies, m.synergies);
    // And through the reader closure.
    let via_text = load_text(DEFAULT_MODEL_TOML).unwrap();
    assert_eq!(via_text.params(), m.params());
    // Provenance: both data files with their hashes.
    assert_eq!(m.sources.len(), 2, "{:?}", m.sources);
    for (file, hash) in &m.sources {
        assert_eq!(&sha256_hex(&repo_reader(file).unwrap()), hash);
    }
}

#[test]
fn params_are_unique_and_round_trip() {
    let m = Model::default();
    let params = m.params();
    let mut seen = HashSet::new();
    for p in &params {
        assert!(seen.insert(p.path.clone()), "duplicate parameter path {}", p.path);
        assert!(p.min <= p.max && p.value.is_finite(), "{}", p.path);
        assert!(p.value >= p.min && p.value <= p.max, "{} = {} outside [{}, {}]", p.path, p.value, p.min, p.max);
        assert!(!p.unit.is_empty(), "{} has no unit", p.path);
    }
    for key in ["chair.height_m", "postural.delay_s", "synergy.3.onset_shift_s", "synergy.3.amplitude_scale", "simulation.dt_s"] {
        assert!(seen.contains(key), "{key} is not addressable");
    }
    for p in &params {
        // Its own value, and a different in-range value, come back unchanged.
        let mut mm = m.clone();
        mm.set_param(&p.path, p.value).unwrap();
        assert_eq!(mm.get_param(&p.path).unwrap(), p.value);
        let other = if p.value < p.max { p.value + 0.5 * (p.max - p.value) } else { p.min + 0.5 * (p.max - p.min) };
        mm.set_param(&p.path, other).unwrap();
        assert_eq!(mm.get_param(&p.path).unwrap(), other, "{}", p.path);
        // Nothing else changed.
        for (a, b) in mm.params().iter().zip(&params) {
            if a.path != p.path {
                assert_eq!(a.value, b.value, "setting {} changed {}", p.path, a.path);
            }
        }
    }
    // Switches are addressable as 0/1.
    let mut mm = m.clone();
    for key in ["chair.enabled", "postural.enabled", "postural.anti_windup", "outcome.early_stop"] {
        for v in [0.0, 1.0] {
            mm.set_param(key, v).unwrap();
            assert_eq!(mm.get_param(key).unwrap(), v);
        }
        assert_msg(&mm.set_param(key, 0.5).unwrap_err(), &[key, "0.5", "0 (false) or 1 (true)"]);
    }
}

#[test]
fn set_param_errors_name_key_value_and_range() {
    let mut m = Model::default();
    let e = m.set_param("chair.height_m", 7.0).unwrap_err();
    assert!(matches!(e, ModelError::OutOfRange { .. }));
    assert_msg(&e, &["chair.height_m", "7", "[0.1, 1.5]"]);
    assert_msg(&m.set_param("chair.height_m", f64::NAN).unwrap_err(), &["chair.height_m", "NaN", "not a finite number"]);
    assert_msg(&m.set_param("chair.height_m", f64::INFINITY).unwrap_err(), &["chair.height_m", "not a finite number"]);
    let e = m.set_param("chair.heigth_m", 0.5).unwrap_err();
    assert!(matches!(e, ModelError::UnknownKey { .. }));
    assert_msg(&e, &["chair.heigth_m", "chair.height_m"]);
    let n = m.synergies.len();
    assert_msg(&m.set_param(&format!("synergy.{}.onset_shift_s", n + 1), 0.0).unwrap_err(), &[&format!("1..={n}")]);
    assert_msg(&m.set_choice("impedance.form", "springy").unwrap_err(), &["impedance.form", "springy", "'own_posture'"]);
    // A failed set leaves the model unchanged.
    assert_eq!(m.get_param("chair.height_m").unwrap(), Model::default().chair.height_m);
}

#[test]
fn out_of_range_value_in_a_file() {
    let e = err_of(&with_line("chair", "height_m", "5.0"));
    assert!(matches!(e, ModelError::OutOfRange { .. }), "{e}");
    assert_msg(&e, &["chair.height_m", "= 5", "[0.1, 1.5]"]);
    let e = err_of(&with_line("postural", "torque_max_nm", "-3.0"));
    assert_msg(&e, &["postural.torque_max_nm", "-3", "[0, 100000]"]);
    let e = err_of(&with_line("segments.thigh", "mass_kg", "0"));
    assert_msg(&e, &["segments.thigh.mass_kg", "0", "[0.01, 300]"]);
}

#[test]
fn nan_in_a_file() {
    let e = err_of(&with_line("chair", "stiffness_npm", "nan"));
    assert!(matches!(e, ModelError::NotFinite { .. }), "{e}");
    assert_msg(&e, &["chair.stiffness_npm", "NaN", "not a finite number"]);
    let e = err_of(&with_line("body", "gravity_mps2", "inf"));
    assert_msg(&e, &["body.gravity_mps2", "not a finite number"]);
}

#[test]
fn unknown_key_in_a_file() {
    let text = DEFAULT_MODEL_TOML.replace("[chair]\n", "[chair]\ncolour_m = 1.0\n");
    assert_ne!(text, DEFAULT_MODEL_TOML);
    let e = err_of(&text);
    assert!(matches!(e, ModelError::Parse { .. }), "{e}");
    assert_msg(&e, &["test.toml", "colour_m"]);
    // An unknown section, too.
    let e = err_of(&format!("{DEFAULT_MODEL_TOML}\n[bogus]\nx = 1\n"));
    assert_msg(&e, &["bogus"]);
    // A text choice that does not exist.
    let e = err_of(&with_line("impedance", "form", "\"springy\""));
    assert_msg(&e, &["springy"]);
}

#[test]
fn missing_and_extra_muscles() {
    let start = DEFAULT_MODEL_TOML.find("[muscles.LD]").unwrap();
    let end = start + DEFAULT_MODEL_TOML[start..].find("\n\n").unwrap();
    let text = format!("{}{}", &DEFAULT_MODEL_TOML[..start], &DEFAULT_MODEL_TOML[end..]);
    let e = err_of(&text);
    assert_msg(&e, &["muscles.LD", "missing"]);
    let text = DEFAULT_MODEL_TOML.replace("[muscles.LD]", "[muscles.XX]");
    let e = err_of(&text);
    assert_msg(&e, &["muscles.", "LD"]);
    let extra = format!("{DEFAULT_MODEL_TOML}\n[muscles.PSOAS]\nf_max_n = 1\nl_opt_m = 0.1\nl_slack_m = 0.1\n");
    assert_msg(&err_of(&extra), &["muscles.PSOAS", "unknown muscle"]);
}

#[test]
fn hash_mismatch() {
    // Flip the reference file's hash.
    let line = DEFAULT_MODEL_TOML.lines().skip_while(|l| !l.starts_with("[reference]")).find(|l| l.starts_with("sha256")).unwrap();
    let bad = "0".repeat(64);
    let text = DEFAULT_MODEL_TOML.replace(line, &format!("sha256 = \"{bad}\""));
    let e = err_of(&text);
    assert!(matches!(e, ModelError::HashMismatch { .. }), "{e}");
    // The file's own hash is not shown (it may be any file): the model file's is.
    let actual = sha256_hex(&repo_reader("reference_motion.csv").unwrap());
    assert_msg(&e, &["reference_motion.csv", "reference.sha256", &bad]);
    assert!(!e.to_string().contains(&actual), "{e}");
    // And for the synergy file.
    let line = DEFAULT_MODEL_TOML.lines().skip_while(|l| !l.starts_with("[synergies]")).find(|l| l.starts_with("sha256")).unwrap();
    let e = err_of(&DEFAULT_MODEL_TOML.replace(line, &format!("sha256 = \"{bad}\"")));
    assert_msg(&e, &["nominal_synergies.toml", "hash mismatch"]);
    // A missing data file.
    let e = err_of(&DEFAULT_MODEL_TOML.replace("file = \"reference_motion.csv\"", "file = \"nowhere.csv\""));
    assert!(matches!(e, ModelError::Io { .. }), "{e}");
    assert_msg(&e, &["nowhere.csv"]);
}

/// Load the default model with its reference CSV replaced by `csv` (hash updated to match).
fn with_reference_csv(csv: &str) -> Result<Model, ModelError> {
    let line = DEFAULT_MODEL_TOML.lines().skip_while(|l| !l.starts_with("[reference]")).find(|l| l.starts_with("sha256")).unwrap();
    let text = DEFAULT_MODEL_TOML.replace(line, &format!("sha256 = \"{}\"", sha256_hex(csv.as_bytes())));
    let csv = csv.to_string();
    Model::from_toml_str(&text, "test.toml", &move |name| {
        if name == "reference_motion.csv" {
            Ok(csv.as_bytes().to_vec())
        } else {
            repo_reader(name)
        }
    })
}

#[test]
fn wrong_reference_csv() {
    let good = String::from_utf8(repo_reader("reference_motion.csv").unwrap()).unwrap();
    // The unmodified file passes through the same path.
    with_reference_csv(&good).unwrap();
    // A missing column.
    let bad = good.replacen("qd_trunk_radps", "qd_torso_radps", 1);
    assert_msg(&with_reference_csv(&bad).unwrap_err(), &["reference_motion.csv", "missing column 'qd_trunk_radps'"]);
    // A cell that is not a number.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let hdr = lines.iter().position(|l| l.starts_with("t_s")).unwrap();
    let mut cells: Vec<String> = lines[hdr + 3].split(',').map(String::from).collect();
    cells[2] = "abc".into();
    lines[hdr + 3] = cells.join(",");
    let e = with_reference_csv(&(lines.join("\n") + "\n")).unwrap_err();
    assert!(matches!(e, ModelError::Parse { .. }));
    assert_msg(&e, &["row 3", "q_knee_rad", "'abc' is not a number"]);
    // Non-uniform time.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[hdr + 5].split(',').map(String::from).collect();
    let t: f64 = cells[0].parse().unwrap();
    cells[0] = format!("{}", t + 0.003);
    lines[hdr + 5] = cells.join(",");
    assert_msg(&with_reference_csv(&(lines.join("\n") + "\n")).unwrap_err(), &["uniformly spaced"]);
    // Too short, and a non-finite value.
    assert_msg(&with_reference_csv(&(lines[..=hdr + 1].join("\n") + "\n")).unwrap_err(), &["at least 2"]);
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[hdr + 2].split(',').map(String::from).collect();
    cells[1] = "NaN".into();
    lines[hdr + 2] = cells.join(",");
    assert_msg(&with_reference_csv(&(lines.join("\n") + "\n")).unwrap_err(), &["reference", "non-finite"]);
}

#[test]
fn delay_between_zero_and_one_step() {
    let e = err_of(&with_line("postural", "delay_s", "0.0005"));
    assert!(matches!(e, ModelError::OutOfRange { .. }), "{e}");
    assert_msg(&e, &["postural.delay_s", "0.0005", "0 or at least simulation.dt_s = 0.001"]);
    // 0 and one step are fine.
    load_text(&with_line("postural", "delay_s", "0.0")).unwrap();
    load_text(&with_line("postural", "delay_s", "0.001")).unwrap();
}

#[test]
fn com_beyond_the_segment() {
    let e = err_of(&with_line("segments.shank", "com_from_distal_m", "0.5"));
    assert_msg(&e, &["segments.shank.com_from_distal_m", "0.5", "segments.shank.length_m = 0.441"]);
}

#[test]
fn inconsistent_ranges_and_synergies() {
    assert_msg(&err_of(&with_line("chair", "seat_x_min_m", "0.0")), &["chair.seat_x_min_m", "chair.seat_x_max_m"]);
    assert_msg(&err_of(&with_line("outcome", "support_x_max_m", "-0.5")), &["outcome.support_x_min_m", "outcome.support_x_max_m"]);
    // Inline synergies: a trapezoid out of order, an unknown muscle, shifts of the wrong length.
    let inline = |syn: &str, extra: &str| {
        let start = DEFAULT_MODEL_TOML.find("[synergies]").unwrap();
        let end = start + DEFAULT_MODEL_TOML[start..].find("\n\n").unwrap();
        format!("{}[synergies]\n{extra}\n{syn}{}", &DEFAULT_MODEL_TOML[..start], &DEFAULT_MODEL_TOML[end..])
    };
    let ok = "[[synergies.synergy]]\nweights = { VAS = 0.5 }\ntrapezoid = { onset_s = 0.3, rise_end_s = 0.5, plateau_end_s = 0.8, offset_s = 1.0, amplitude = 1.0 }\n";
    let m = load_text(&inline(ok, "")).unwrap();
    assert_eq!(m.synergies.len(), 1);
    let bad = ok.replace("rise_end_s = 0.5", "rise_end_s = 0.9");
    assert_msg(&err_of(&inline(&bad, "")), &["synergy.1.rise_end_s", "synergy.1.plateau_end_s"]);
    let bad = ok.replace("VAS", "QUAD");
    assert_msg(&err_of(&inline(&bad, "")), &["synergy.1.weight.QUAD", "unknown muscle"]);
    assert_msg(&err_of(&inline(ok, "onset_shift_s = [0.0, 0.1]")), &["synergies.onset_shift_s", "2 values for 1 synergies"]);
    let m = load_text(&inline(ok, "onset_shift_s = [0.05]\namplitude_scale = [1.5]")).unwrap();
    assert_eq!((m.synergies[0].onset_shift_s, m.synergies[0].amplitude_scale), (0.05, 1.5));
    let bad = ok.replace("weights = { VAS = 0.5 }", "weights = { VAS = 20.0 }");
    assert_msg(&err_of(&inline(&bad, "")), &["synergy.1.weight.VAS", "20", "[0, 10]"]);
    // Both a file and inline synergies.
    let both = inline(ok, "file = \"nominal_synergies.toml\"");
    assert_msg(&err_of(&both), &["synergies", "not both"]);
    // No pattern, or two.
    let none = "[[synergies.synergy]]\nweights = { VAS = 0.5 }\n";
    assert_msg(&err_of(&inline(none, "")), &["synergy.1", "exactly one temporal pattern"]);
}

#[test]
fn sampled_patterns_load_and_validate() {
    let start = DEFAULT_MODEL_TOML.find("[synergies]").unwrap();
    let end = start + DEFAULT_MODEL_TOML[start..].find("\n\n").unwrap();
    let text = |vals: &str, dt: &str| {
        format!(
            "{}[synergies]\n[[synergies.synergy]]\nweights = {{ TA = 1.0 }}\nsampled = {{ t0_s = 0.5, dt_s = {dt}, values = [{vals}] }}\n{}",
            &DEFAULT_MODEL_TOML[..start],
            &DEFAULT_MODEL_TOML[end..]
        )
    };
    let m = load_text(&text("0.0, 0.5, 1.0, 0.5", "0.1")).unwrap();
    // c(t) linear between samples, 0 outside the span.
    let s = &m.synergies[0];
    let c = |t: f64| synstand_core::synergy::synergy_signal(s, t);
    assert_eq!(c(0.4), 0.0);
    assert!((c(0.55) - 0.25).abs() < 1e-12);
    assert!((c(0.7) - 1.0).abs() < 1e-12);
    assert_eq!(c(0.9), 0.0);
    assert_msg(&err_of(&text("0.0", "0.1")), &["synergy.1.sampled", "at least 2"]);
    assert_msg(&err_of(&text("0.0, -1.0", "0.1")), &["synergy.1.sampled.values[1]", "-1"]);
    assert_msg(&err_of(&text("0.0, 1.0", "0.0")), &["synergy.1.sampled", "dt_s"]);
}

#[test]
fn embedded_variants_equal_their_files() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for name in synstand_core::load::VARIANTS {
        let embedded = Model::variant(name).expect("embedded variant loads");
        let file = Model::from_toml_file(&dir.join(format!("{name}.toml"))).expect("variant file loads");
        assert_eq!(embedded.params(), file.params(), "{name}");
        assert_eq!(embedded.choices(), file.choices(), "{name}");
        assert_ne!(embedded.params(), Model::default().params(), "{name} must differ from the default");
    }
    let err = Model::variant("nope").unwrap_err().to_string();
    assert!(err.contains("nope") && err.contains("reference_impedance"), "{err}");
}

#[test]
fn with_changes_validates_the_batch_as_a_whole() {
    use synstand_core::model::ParamValue::{Bool, Choice, Number};
    let m = Model::default();
    // Through an inconsistent state (min above the old max), consistent at the end: accepted.
    let (lo, hi) = (m.get_param("chair.seat_x_max_m").unwrap() + 0.1, m.get_param("chair.seat_x_max_m").unwrap() + 0.2);
    let mm = m
        .with_changes([
            ("chair.seat_x_min_m", Number(lo)),
            ("chair.seat_x_max_m", Number(hi)),
            ("postural.enabled", Bool(false)),
            ("impedance.form", Choice("none".into())),
        ])
        .unwrap();
    assert_eq!((mm.get_param("chair.seat_x_min_m").unwrap(), mm.get_param("postural.enabled").unwrap()), (lo, 0.0));
    // Inconsistent at the end: the validation error, and the original is untouched.
    let e = m.with_changes([("chair.seat_x_min_m", Number(lo))]).unwrap_err();
    assert_msg(&e, &["chair.seat_x_min_m", "must not exceed", "chair.seat_x_max_m"]);
    assert_msg(&m.with_changes([("chair.height_m", Number(7.0))]).unwrap_err(), &["chair.height_m", "7"]);
    assert_eq!(m, Model::default());
}
