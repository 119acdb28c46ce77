//! Reading a fit JSON file for `plot`, `render` and `report`: what `facetfit fit --json` prints
//! (an array of objects), one such object, or a bare parameter object as `eval --json`'s
//! `params`. Each entry's model parameters are the `ModelParams` fields; `eps`, `rmse`,
//! `preset` and `options.smith` are read when present and every other field is ignored.
//!
//! Owns: this file format's reading and its messages. Must not touch: the models' ranges
//! (`ModelParams::to_model` checks them).

use crate::brdf::{ModelKind, ModelParams, Smith};
use crate::fit::SmithForm;
use anyhow::{Context, bail};
use std::path::Path;

/// One fit read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct FitEntry {
    /// The model's parameters.
    pub params: ModelParams,
    /// The Smith form it was fitted with (separable when the file does not say).
    pub smith: Smith,
    /// ε, when the file has it.
    pub eps: Option<f64>,
    /// RMSE, when the file has it.
    pub rmse: Option<f64>,
    /// The preset, when the file has it.
    pub preset: Option<String>,
}

/// Read the fits of `path`, keeping those of `models` (every model when empty), in the
/// file's order.
pub fn read(path: &Path, models: &[ModelKind]) -> anyhow::Result<Vec<FitEntry>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the fit file {}", path.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not JSON; it takes what `facetfit fit --json` prints",
            path.display()
        )
    })?;
    let items = match value {
        serde_json::Value::Array(items) => items,
        obj @ serde_json::Value::Object(_) => vec![obj],
        _ => bail!(
            "{}: expected an array of fits (what `facetfit fit --json` prints) or one fit object",
            path.display()
        ),
    };
    let mut out = Vec::new();
    for (k, item) in items.into_iter().enumerate() {
        let entry = entry(item).with_context(|| format!("{}: fit {}", path.display(), k + 1))?;
        if models.is_empty() || models.contains(&entry.params.model) {
            out.push(entry);
        }
    }
    if out.is_empty() {
        bail!(
            "{} has no fit of the model(s) asked for ({})",
            path.display(),
            models
                .iter()
                .map(|m| m.name())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(out)
}

fn entry(item: serde_json::Value) -> anyhow::Result<FitEntry> {
    let serde_json::Value::Object(mut map) = item else {
        bail!("not a JSON object");
    };
    let number = |map: &serde_json::Map<String, serde_json::Value>, key: &str| {
        map.get(key).and_then(serde_json::Value::as_f64)
    };
    let eps = number(&map, "eps");
    let rmse = number(&map, "rmse");
    let preset = map
        .get("preset")
        .and_then(|v| v.as_str())
        .map(str::to_string);
    let smith = match map.get("options").and_then(|o| o.get("smith")) {
        Some(v) => Smith::from(
            serde_json::from_value::<SmithForm>(v.clone())
                .context("options.smith is not separable or height-correlated")?,
        ),
        None => Smith::Separable,
    };
    // the extras `fit --json` adds beside the parameters
    for key in [
        "eps",
        "rmse",
        "n_pairs",
        "wall_s",
        "evaluations",
        "preset",
        "seed",
        "warnings",
        "options",
    ] {
        map.remove(key);
    }
    let params: ModelParams = serde_json::from_value(serde_json::Value::Object(map))
        .context("its model parameters do not parse")?;
    params
        .to_model_with(smith)
        .context("its parameters do not make a model")?;
    Ok(FitEntry {
        params,
        smith,
        eps,
        rmse,
        preset,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> tempfile::NamedTempFile {
        let f = tempfile::NamedTempFile::new().expect("temp file");
        std::fs::write(f.path(), text).expect("write");
        f
    }

    #[test]
    fn an_array_from_fit_json_reads_with_its_figures() {
        let f = write(
            r#"[{"model":"ggx","rho":[0.1,0.2,0.3],"ks":[1,1,1],"ni":1.5,"sigma":0.2,"gamma":2,
                "eps":0.01,"rmse":0.5,"preset":"fast","options":{"smith":"height-correlated"}},
                {"model":"low","rho":[0.1,0.1,0.1],"A":[1,1,1],"ni":1.5,"B":100,"C":0.8,
                "sigma":null,"gamma":null}]"#,
        );
        let all = read(f.path(), &[]).expect("reads");
        assert_eq!(all.len(), 2);
        assert_eq!(all[0].params.model, ModelKind::Ggx);
        assert_eq!(all[0].eps, Some(0.01));
        assert_eq!(all[0].smith, Smith::HeightCorrelated);
        assert_eq!(all[1].smith, Smith::Separable);
        let low = read(f.path(), &[ModelKind::Low]).expect("reads");
        assert_eq!(low.len(), 1);
        let none = read(f.path(), &[ModelKind::Std]).expect_err("no std fit");
        assert!(
            format!("{none:#}").contains("no fit of the model"),
            "{none:#}"
        );
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        let f = write("[1]");
        let e = read(f.path(), &[]).expect_err("not an object");
        assert!(
            format!("{e:#}").contains("fit 1: not a JSON object"),
            "{e:#}"
        );
        let f = write(
            r#"{"model":"ggx","rho":[0.1,0.2,0.3],"ks":[1,1,1],"ni":1.5,"sigma":7,"gamma":2}"#,
        );
        let e = read(f.path(), &[]).expect_err("sigma out of range");
        assert!(format!("{e:#}").contains("sigma"), "{e:#}");
        let f = write("nope");
        assert!(format!("{:#}", read(f.path(), &[]).expect_err("x")).contains("is not JSON"));
    }
}
