//! Hostile model files (issue 16): `extends` cycles and depth, non-model targets whose content
//! must not be printed, files that are not regular, booleans given for numbers.

use crate::common::{models_dir, repo_reader};
use std::collections::BTreeMap;
use std::path::PathBuf;
use synstand_core::error::{ModelError, Result};
use synstand_core::load::{DEFAULT_MODEL_TOML, MAX_EXTENDS_DEPTH};
use synstand_core::model::{Model, ParamValue};

/// Load `top` from an in-memory set of files (the repository's data files behind them).
fn load_mem(files: &BTreeMap<String, String>, top: &str) -> Result<Model> {
    let files = files.clone();
    let text = files[top].clone();
    Model::from_toml_str(&text, top, &move |name| match files.get(name) {
        Some(t) => Ok(t.as_bytes().to_vec()),
        None => repo_reader(name),
    })
}

fn msg(e: &ModelError) -> String {
    e.to_string()
}

/// A fresh temporary folder of this test process.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synstand-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn extends_itself_is_a_cycle() {
    let files = BTreeMap::from([("a.toml".to_string(), "extends = \"a.toml\"\n".to_string())]);
    let e = load_mem(&files, "a.toml").unwrap_err();
    assert!(msg(&e).contains("extends: cycle a.toml → a.toml"), "{e}");
}

#[test]
fn extends_cycle_through_others() {
    let files = BTreeMap::from([
        ("a.toml".to_string(), "extends = \"b.toml\"\n".to_string()),
        ("b.toml".to_string(), "extends = \"c.toml\"\n".to_string()),
        ("c.toml".to_string(), "extends = \"a.toml\"\n".to_string()),
    ]);
    let e = load_mem(&files, "a.toml").unwrap_err();
    assert!(msg(&e).contains("cycle a.toml → b.toml → c.toml → a.toml"), "{e}");
}

/// A chain of `n` files in all: v0 extends v1 … extends default.toml (the last file).
fn chain(n: usize) -> BTreeMap<String, String> {
    let mut files = BTreeMap::new();
    for i in 0..n - 1 {
        let next = if i + 2 == n { "default.toml".to_string() } else { format!("v{}.toml", i + 1) };
        files.insert(format!("v{i}.toml"), format!("extends = \"{next}\"\n[set]\n\"chair.height_m\" = 0.{}\n", 40 + i % 10));
    }
    files.insert("default.toml".into(), DEFAULT_MODEL_TOML.into());
    files
}

#[test]
fn extends_depth_limit() {
    assert_eq!(MAX_EXTENDS_DEPTH, 16);
    // 16 files in all load (the outermost [set] wins) …
    let m = load_mem(&chain(MAX_EXTENDS_DEPTH), "v0.toml").unwrap();
    assert_eq!(m.chair.height_m, 0.40);
    // … 17 do not, with the chain named.
    let e = load_mem(&chain(MAX_EXTENDS_DEPTH + 1), "v0.toml").unwrap_err();
    let s = msg(&e);
    assert!(
        s.contains("deeper than the limit of 16 files") && s.contains("v0.toml → v1.toml") && s.contains("v15.toml → default.toml"),
        "{s}"
    );
    // A chain of 1,200 (segfaulted by stack overflow before) is refused quickly.
    let t = std::time::Instant::now();
    let e = load_mem(&chain(1200), "v0.toml").unwrap_err();
    assert!(msg(&e).contains("deeper than the limit"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 5.0);
}

#[test]
fn extends_cycle_on_disk_by_other_names() {
    let d = temp_dir("cycle");
    std::fs::write(d.join("a.toml"), "extends = \"./sub/../a.toml\"\n").unwrap();
    std::fs::create_dir_all(d.join("sub")).unwrap();
    let e = Model::from_toml_file(&d.join("a.toml")).unwrap_err();
    assert!(msg(&e).contains("cycle") && msg(&e).contains("a.toml → ./sub/../a.toml"), "{e}");
    // Two files extending each other.
    std::fs::write(d.join("b.toml"), "extends = \"c.toml\"\n").unwrap();
    std::fs::write(d.join("c.toml"), "extends = \"b.toml\"\n").unwrap();
    let e = Model::from_toml_file(&d.join("b.toml")).unwrap_err();
    assert!(msg(&e).contains("cycle") && msg(&e).contains("→ c.toml → b.toml"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn extends_a_non_model_file_does_not_print_it() {
    let d = temp_dir("leak");
    let secret = "SECRET-LINE-4242 root:x:0:0:root:/root:/bin/bash";
    std::fs::write(d.join("secret.txt"), format!("{secret}\nmore secret\n")).unwrap();
    std::fs::write(d.join("v.toml"), "extends = \"secret.txt\"\n").unwrap();
    let e = Model::from_toml_file(&d.join("v.toml")).unwrap_err();
    let s = msg(&e);
    assert!(!s.contains("SECRET") && !s.contains("root:x") && s.contains("secret.txt") && s.contains("line 1"), "{s}");
    // A TOML file that is not a model: the schema error, not its values.
    std::fs::write(d.join("other.toml"), "password = \"hunter2-SECRET\"\n").unwrap();
    std::fs::write(d.join("w.toml"), "extends = \"other.toml\"\n").unwrap();
    let s = msg(&Model::from_toml_file(&d.join("w.toml")).unwrap_err());
    assert!(!s.contains("hunter2") && !s.contains("password") && s.contains("other.toml: not a model file"), "{s}");
    std::fs::write(d.join("other.toml"), "simulation = \"hunter2-SECRET\"\n").unwrap();
    let s = msg(&Model::from_toml_file(&d.join("w.toml")).unwrap_err());
    assert!(!s.contains("hunter2") && s.contains("not a model file"), "{s}");
    // /etc/passwd (absolute) likewise.
    if std::path::Path::new("/etc/passwd").is_file() {
        std::fs::write(d.join("p.toml"), "extends = \"/etc/passwd\"\n").unwrap();
        let s = msg(&Model::from_toml_file(&d.join("p.toml")).unwrap_err());
        assert!(!s.contains("root") && s.contains("/etc/passwd"), "{s}");
    }
    // Binary content.
    std::fs::write(d.join("bin.dat"), [0xff_u8, 0xfe, 0x00, 0x41]).unwrap();
    std::fs::write(d.join("b.toml"), "extends = \"bin.dat\"\n").unwrap();
    let s = msg(&Model::from_toml_file(&d.join("b.toml")).unwrap_err());
    assert!(s.contains("not UTF-8"), "{s}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn files_that_are_not_regular_are_refused_unread() {
    let d = temp_dir("devzero");
    if std::path::Path::new("/dev/zero").exists() {
        // Outside the model's folder: refused unread; inside an allowed one, not a regular file.
        std::fs::write(d.join("z.toml"), "extends = \"/dev/zero\"\n").unwrap();
        let t = std::time::Instant::now();
        let s = msg(&Model::from_toml_file(&d.join("z.toml")).unwrap_err());
        assert!(s.contains("extends = \"/dev/zero\" is outside"), "{s}");
        let s = msg(&Model::from_toml_file_with(&d.join("z.toml"), &[PathBuf::from("/dev")]).unwrap_err());
        assert!(s.contains("/dev/zero") && s.contains("not a regular file"), "{s}");
        assert!(t.elapsed().as_secs_f64() < 1.0);
        let s = msg(&Model::from_toml_file(std::path::Path::new("/dev/zero")).unwrap_err());
        assert!(s.contains("not a regular file"), "{s}");
    }
    // A folder.
    std::fs::write(d.join("f.toml"), "extends = \".\"\n").unwrap();
    let s = msg(&Model::from_toml_file(&d.join("f.toml")).unwrap_err());
    assert!(s.contains("not a regular file"), "{s}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_variant_on_disk_still_loads() {
    let m = Model::from_toml_file(&models_dir().join("own_posture.toml")).unwrap();
    assert_eq!(m, Model::variant("own_posture").unwrap());
}

#[test]
fn booleans_are_not_numbers() {
    let mut m = Model::default();
    let e = m.set_value("segments.hat.mass_kg", &ParamValue::Bool(true)).unwrap_err();
    let s = msg(&e);
    assert!(s.contains("segments.hat.mass_kg") && s.contains("boolean") && s.contains("[0.01, 300] kg"), "{s}");
    // A switch takes a bool.
    m.set_value("chair.enabled", &ParamValue::Bool(false)).unwrap();
    assert!(!m.chair.enabled);
    // An unknown key stays an unknown key.
    assert!(matches!(m.set_value("segments.hat.mass", &ParamValue::Bool(true)), Err(ModelError::UnknownKey { .. })));
    // In a variant file's [set].
    let files = BTreeMap::from([
        ("v.toml".to_string(), "extends = \"default.toml\"\n[set]\n\"segments.hat.mass_kg\" = true\n".to_string()),
        ("default.toml".to_string(), DEFAULT_MODEL_TOML.to_string()),
    ]);
    let s = msg(&load_mem(&files, "v.toml").unwrap_err());
    assert!(s.contains("segments.hat.mass_kg") && s.contains("boolean"), "{s}");
    // NaN and inf in a variant's [set] are refused.
    for v in ["nan", "inf", "-inf"] {
        let files = BTreeMap::from([
            ("v.toml".to_string(), format!("extends = \"default.toml\"\n[set]\n\"chair.height_m\" = {v}\n")),
            ("default.toml".to_string(), DEFAULT_MODEL_TOML.to_string()),
        ]);
        let s = msg(&load_mem(&files, "v.toml").unwrap_err());
        assert!(s.contains("chair.height_m") && s.contains("not a finite number"), "{s}");
    }
}

#[test]
fn unknown_keys_in_a_variant_file() {
    for (extra, key) in [("[model]\nnam = \"x\"\n", "model.nam"), ("[synergies]\nfile = \"s.toml\"\nsha = \"0\"\n", "synergies.sha")] {
        let files = BTreeMap::from([
            ("v.toml".to_string(), format!("extends = \"default.toml\"\n{extra}")),
            ("default.toml".to_string(), DEFAULT_MODEL_TOML.to_string()),
        ]);
        let s = msg(&load_mem(&files, "v.toml").unwrap_err());
        assert!(s.contains(key) && s.contains("unknown key"), "{s}");
    }
    let files = BTreeMap::from([
        ("v.toml".to_string(), "extends = \"default.toml\"\n[model]\nname = 3\n".to_string()),
        ("default.toml".to_string(), DEFAULT_MODEL_TOML.to_string()),
    ]);
    let s = msg(&load_mem(&files, "v.toml").unwrap_err());
    assert!(s.contains("model.name: 3: must be text"), "{s}");
}

#[test]
fn messages_name_the_field_value_range_and_unit() {
    let mut m = Model::default();
    assert_eq!(msg(&m.set_param("chair.height_m", 9.0).unwrap_err()), "chair.height_m = 9 is out of range: allowed [0.1, 1.5] m");
    assert_eq!(
        msg(&m.set_param("chair.height_m", f64::NAN).unwrap_err()),
        "chair.height_m = NaN is not a finite number: allowed [0.1, 1.5] m"
    );
    // A plain number (unit "1") shows the range only.
    assert_eq!(
        msg(&m.set_param("synergy.2.amplitude_scale", -1.0).unwrap_err()),
        "synergy.2.amplitude_scale = -1 is out of range: allowed [0, 10]"
    );
    assert!(msg(&m.set_param("synergy.1.onset_shift_s", f64::INFINITY).unwrap_err()).ends_with("allowed [-5, 5] s"));
}
