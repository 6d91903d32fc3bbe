//! Variant files (`extends` a base model, `[set]` changes, optional `[synergies]`) and
//! replacing a model's synergy set.

use super::paths::FileName;
use super::schema::{synergies_from_specs, SynergyFile};
use super::{read_checked, sha256_hex, ExtendsChain, Source, MAX_EXTENDS_DEPTH};
use crate::error::{ModelError, Result};
use crate::model::{Model, ParamValue};

/// The chain as text: `a.toml → b.toml → …`.
fn chain_text(chain: &ExtendsChain, next: &str) -> String {
    chain.iter().map(|(name, _)| name.as_str()).chain(std::iter::once(next)).collect::<Vec<_>>().join(" → ")
}

impl Model {
    pub(super) fn from_variant(table: toml::Table, file: &str, src: &Source, chain: &ExtendsChain) -> Result<Model> {
        let mut base_name = String::new();
        let mut model: Option<Model> = None;
        for (key, value) in &table {
            match (key.as_str(), value) {
                ("extends", toml::Value::String(b)) => {
                    let named = FileName { file, field: "extends", name: b };
                    let key = (src.key)(&named)?;
                    if chain.iter().any(|(_, k)| *k == key) {
                        return Err(ModelError::invalid(
                            "extends",
                            format!("cycle {}: a model file cannot extend itself, directly or through others", chain_text(chain, b)),
                        ));
                    }
                    if chain.len() >= MAX_EXTENDS_DEPTH {
                        return Err(ModelError::invalid(
                            "extends",
                            format!(
                                "chain {} is deeper than the limit of {MAX_EXTENDS_DEPTH} files: extend a file nearer the base",
                                chain_text(chain, b)
                            ),
                        ));
                    }
                    let bytes = (src.read)(&named)?;
                    let text = String::from_utf8(bytes)
                        .map_err(|_| ModelError::Parse { file: b.clone(), message: "not UTF-8 text (not a model file?)".into() })?;
                    base_name = b.clone();
                    let mut next = chain.to_vec();
                    next.push((b.clone(), key));
                    model = Some(Model::from_toml_in(&text, b, src, &next, true)?);
                }
                ("extends", v) => return Err(ModelError::invalid("extends", format!("{v}: must be a file name"))),
                ("model" | "synergies", toml::Value::Table(t)) => {
                    let allowed: &[&str] = if key == "model" { &["name", "description"] } else { &["file", "sha256"] };
                    if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
                        return Err(ModelError::invalid(
                            format!("{key}.{k}"),
                            format!("unknown key in a variant file's [{key}]: allowed {allowed:?}"),
                        ));
                    }
                    if let Some((k, v)) = t.iter().find(|(_, v)| !v.is_str()) {
                        return Err(ModelError::invalid(format!("{key}.{k}"), format!("{v}: must be text")));
                    }
                }
                ("set", toml::Value::Table(_)) => {}
                (k, _) => {
                    return Err(ModelError::Parse {
                        file: file.into(),
                        message: format!("unknown top-level key '{k}' in a variant file (allowed: extends, [model], [set], [synergies])"),
                    })
                }
            }
        }
        let mut m = model.ok_or_else(|| ModelError::invalid("extends", "missing"))?;
        m.name = format!("{} (variant of {base_name})", file);
        if let Some(toml::Value::Table(meta)) = table.get("model") {
            if let Some(toml::Value::String(n)) = meta.get("name") {
                m.name = n.clone();
            }
        }
        if let Some(toml::Value::Table(set)) = table.get("set") {
            for (path, v) in set {
                match v {
                    toml::Value::Float(x) => m.set_param(path, *x)?,
                    toml::Value::Integer(i) => m.set_param(path, *i as f64)?,
                    toml::Value::Boolean(b) => m.set_value(path, &ParamValue::Bool(*b))?,
                    toml::Value::String(c) => m.set_choice(path, c)?,
                    other => {
                        return Err(ModelError::invalid(path.clone(), format!("{other}: expected a number, a boolean or a text choice")))
                    }
                }
            }
        }
        if let Some(toml::Value::Table(syn)) = table.get("synergies") {
            let (Some(toml::Value::String(f)), Some(toml::Value::String(h))) = (syn.get("file"), syn.get("sha256")) else {
                return Err(ModelError::invalid("synergies", "a variant's [synergies] needs `file` and `sha256`"));
            };
            let (bytes, _) = read_checked(src, &FileName { file, field: "synergies.file", name: f }, h)?;
            let text = String::from_utf8(bytes).map_err(|_| ModelError::Parse { file: f.clone(), message: "not UTF-8 text".into() })?;
            m = m.with_synergy_toml(&text, f)?;
        }
        m.validate()?;
        Ok(m)
    }

    /// Replace the synergy set by the one in a synergy file's TOML text (shifts reset to 0,
    /// scales to 1).
    pub fn with_synergy_toml(&self, text: &str, file: &str) -> Result<Model> {
        let sf: SynergyFile = toml::from_str(text).map_err(|e| ModelError::Parse { file: file.into(), message: e.to_string() })?;
        let mut m = self.clone();
        m.synergies = synergies_from_specs(&sf.synergy, None, None)?;
        m.sources.retain(|(f, _)| !f.ends_with(".toml"));
        m.sources.push((file.into(), sha256_hex(text.as_bytes())));
        m.validate()?;
        Ok(m)
    }
}
