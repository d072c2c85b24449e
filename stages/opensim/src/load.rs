//! Loading a model from a spec: a `.osim` file (read by [`crate::osim`]) or one of body's
//! builtin models, optionally with a variant.

use gaitlab_body::{BodyError, Model, Result, VariantSpec};

/// Load a model from `spec`: a `.osim` path or `builtin:fullbody`, optionally followed by
/// `?variant=<variants>` (see [`VariantSpec::parse`], e.g. `builtin:fullbody?variant=hat`).
/// Returns the model and warnings (e.g. the single line about dropped OpenSim content).
pub fn load_model(spec: &str) -> Result<(Model, Vec<String>)> {
    let (base, variant) = match spec.split_once('?') {
        Some((b, q)) => {
            let mut v = None;
            for kv in q.split('&') {
                match kv.split_once('=') {
                    Some(("variant", val)) => v = Some(val.to_string()),
                    _ => {
                        return Err(BodyError::Input(format!(
                            "unknown model option '{kv}' (only variant=...)"
                        )))
                    }
                }
            }
            (b, v)
        }
        None => (spec, None),
    };
    let (model, warnings) = if base == "builtin:fullbody" {
        (gaitlab_body::builtin::fullbody(), vec![])
    } else if let Some(rest) = base.strip_prefix("builtin:") {
        return Err(BodyError::Input(format!(
            "unknown builtin model '{rest}' (available: builtin:fullbody)"
        )));
    } else {
        let (def, w) = crate::osim::read_osim(std::path::Path::new(base))?;
        (Model::new(def)?, w)
    };
    match variant {
        Some(v) => Ok((model.variant(&VariantSpec::parse(&v)?)?, warnings)),
        None => Ok((model, warnings)),
    }
}
