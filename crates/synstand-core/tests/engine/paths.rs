//! Confined paths (issue 16, item 5): the files a model file names resolve inside its folder
//! (the folder of the file it resolves to) or an allowed data folder; `..`, absolute paths and
//! symbolic links that leave them are refused, naming the field and the name as written; no
//! error shows a referenced file's own hash or content.

use crate::common::models_dir;
use std::path::{Path, PathBuf};
use synstand_core::error::ModelError;
use synstand_core::load::{sha256_hex, DEFAULT_MODEL_TOML};
use synstand_core::model::Model;

/// A fresh temporary folder of this test process.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synstand-paths-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `d` with a copy of the default model and its two data files.
fn model_folder(d: &Path) {
    for f in ["default.toml", "nominal_synergies.toml", "reference_motion.csv"] {
        std::fs::copy(models_dir().join(f), d.join(f)).unwrap();
    }
}

/// The default model text naming `name` as its reference motion file.
fn naming_reference(name: &str) -> String {
    DEFAULT_MODEL_TOML.replace("file = \"reference_motion.csv\"", &format!("file = {name:?}"))
}

fn refused(e: &ModelError, field: &str, name: &str) {
    let s = e.to_string();
    assert!(matches!(e, ModelError::PathRefused { .. }), "{s}");
    assert!(s.contains(&format!("{field} = {name:?}")) && !s.contains('\n'), "{s}");
}

#[cfg(unix)]
#[test]
fn names_leaving_the_folder_are_refused() {
    let root = temp_dir("escape");
    let d = root.join("m");
    std::fs::create_dir_all(&d).unwrap();
    model_folder(&d);
    // The reference file outside the folder: `..`, an absolute path, a link to it.
    std::fs::copy(models_dir().join("reference_motion.csv"), root.join("outside.csv")).unwrap();
    let outside = root.join("outside.csv").display().to_string();
    std::os::unix::fs::symlink(root.join("outside.csv"), d.join("link.csv")).unwrap();
    std::fs::create_dir_all(root.join("elsewhere")).unwrap();
    std::os::unix::fs::symlink(root.join("elsewhere"), d.join("linkdir")).unwrap();
    std::fs::copy(models_dir().join("reference_motion.csv"), root.join("elsewhere/r.csv")).unwrap();
    for name in ["../outside.csv", outside.as_str(), "link.csv", "linkdir/r.csv", "../../../../../../etc/passwd", "/etc/passwd"] {
        std::fs::write(d.join("v.toml"), naming_reference(name)).unwrap();
        let e = Model::from_toml_file(&d.join("v.toml")).unwrap_err();
        refused(&e, "reference.file", name);
        // The link's target is not shown.
        if name.starts_with("link") {
            assert!(!e.to_string().contains("outside.csv") && !e.to_string().contains("elsewhere"), "{e}");
        }
    }
    // The synergy file and `extends` likewise.
    let text = DEFAULT_MODEL_TOML.replace("file = \"nominal_synergies.toml\"", "file = \"../s.toml\"");
    std::fs::write(d.join("v.toml"), text).unwrap();
    refused(&Model::from_toml_file(&d.join("v.toml")).unwrap_err(), "synergies.file", "../s.toml");
    std::fs::write(root.join("base.toml"), DEFAULT_MODEL_TOML).unwrap();
    for name in ["../base.toml", "/etc/passwd"] {
        std::fs::write(d.join("v.toml"), format!("extends = {name:?}\n")).unwrap();
        refused(&Model::from_toml_file(&d.join("v.toml")).unwrap_err(), "extends", name);
    }
    // A variant's [synergies] file.
    std::fs::write(d.join("v.toml"), "extends = \"default.toml\"\n[synergies]\nfile = \"link.csv\"\nsha256 = \"00\"\n").unwrap();
    refused(&Model::from_toml_file(&d.join("v.toml")).unwrap_err(), "synergies.file", "link.csv");
    // Allowing the outside folder as a data folder admits all of them but /etc.
    let allowed = [root.clone()];
    for name in ["../outside.csv", outside.as_str(), "link.csv", "linkdir/r.csv"] {
        std::fs::write(d.join("v.toml"), naming_reference(name)).unwrap();
        let m = Model::from_toml_file_with(&d.join("v.toml"), &allowed).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(m.reference, Model::default().reference);
    }
    std::fs::write(d.join("v.toml"), naming_reference("/etc/passwd")).unwrap();
    refused(&Model::from_toml_file_with(&d.join("v.toml"), &allowed).unwrap_err(), "reference.file", "/etc/passwd");
    std::fs::remove_dir_all(&root).unwrap();
}

#[cfg(unix)]
#[test]
fn names_inside_the_folder_load() {
    let root = temp_dir("inside");
    let real = root.join("real");
    std::fs::create_dir_all(real.join("sub")).unwrap();
    model_folder(&real);
    // The model reached through a linked folder (as the repository's models/ → assets/).
    std::os::unix::fs::symlink(&real, root.join("linked")).unwrap();
    let m = Model::from_toml_file(&root.join("linked/default.toml")).unwrap();
    assert_eq!(m, Model::default());
    // A linked model file: its folder is the folder it resolves to.
    std::os::unix::fs::symlink(real.join("default.toml"), root.join("default.toml")).unwrap();
    assert_eq!(Model::from_toml_file(&root.join("default.toml")).unwrap(), Model::default());
    // `..` that stays inside, an absolute path inside, a link inside to a file inside.
    std::os::unix::fs::symlink(real.join("reference_motion.csv"), real.join("inner_link.csv")).unwrap();
    let absolute = real.join("reference_motion.csv").display().to_string();
    for name in
        ["sub/../reference_motion.csv", "./reference_motion.csv", absolute.as_str(), "inner_link.csv", "../real/reference_motion.csv"]
    {
        std::fs::write(real.join("v.toml"), naming_reference(name)).unwrap();
        let m = Model::from_toml_file(&root.join("linked/v.toml")).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(m.reference, Model::default().reference);
    }
    // A data folder is searched after the model's own.
    let data = root.join("data");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::rename(real.join("nominal_synergies.toml"), data.join("nominal_synergies.toml")).unwrap();
    let e = Model::from_toml_file(&real.join("default.toml")).unwrap_err();
    assert!(matches!(e, ModelError::NotFound { .. }) && e.to_string().contains("synergies.file"), "{e}");
    assert_eq!(Model::from_toml_file_with(&real.join("default.toml"), std::slice::from_ref(&data)).unwrap(), Model::default());
    // A data folder that does not exist is refused by name.
    let e = Model::from_toml_file_with(&real.join("default.toml"), &[root.join("nowhere")]).unwrap_err();
    assert!(e.to_string().contains("data folder") && e.to_string().contains("nowhere"), "{e}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_hash_mismatch_shows_the_expected_hash_only() {
    let d = temp_dir("hash");
    model_folder(&d);
    let secret = "SECRET-4242 root:x:0:0\n";
    std::fs::write(d.join("notes.txt"), secret).unwrap();
    std::fs::write(d.join("v.toml"), naming_reference("notes.txt")).unwrap();
    let e = Model::from_toml_file(&d.join("v.toml")).unwrap_err();
    let s = e.to_string();
    let expected = "f729d9c2a20ba00bff00a5a8e671b9d9e9453dc81f75116ae3fd68471ddcb2d3";
    assert!(matches!(e, ModelError::HashMismatch { .. }), "{s}");
    assert!(s.contains("notes.txt: content hash mismatch") && s.contains("reference.sha256") && s.contains(expected), "{s}");
    assert!(!s.contains(&sha256_hex(secret.as_bytes())) && !s.contains("SECRET"), "{s}");
    std::fs::remove_dir_all(&d).unwrap();
}
