//! Explicit inputs that a stage's plan hands to its run: which model a node uses and how the
//! lab's axes map onto it. A plan computes them from the session; the run reads them back from
//! its configuration (so they are in its key) and never looks at the session.

use std::path::{Path, PathBuf};

use gaitlab_body as body;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::node;
use crate::engine::{Inputs, NodeId, StageError};
use crate::session::{Axis, Device, Session, Trial};

/// Lab to model axes (the model is y-up) for the lab's vertical axis: for `z`,
/// (x, y, z)_lab -> (x, z, -y)_model.
pub fn lab_to_model(vertical: Axis, p: [f64; 3]) -> Vector3<f64> {
    match vertical {
        Axis::Z => Vector3::new(p[0], p[2], -p[1]),
        Axis::X => Vector3::new(p[1], p[0], -p[2]),
        Axis::Y => Vector3::new(p[0], p[1], p[2]),
    }
}

/// The model one node computes on.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ModelSpec {
    /// `[model] source` as written (`builtin:...` or a path relative to the session).
    pub source: String,
    /// The variant applied on top (`[model] variant`, plus `orthoses` for a trial whose device
    /// lists them); empty: none.
    pub variant: String,
    /// The `scale` stage's scaled model replaces the source.
    pub scaled: bool,
    /// The `register` stage's model (the scaled model with the capture's markers registered)
    /// replaces the scaled one.
    #[serde(default)]
    pub registered: bool,
    /// Lab vertical axis (`[events] vertical_axis`): the lab-to-model frame change.
    pub vertical_axis: Axis,
}

impl ModelSpec {
    /// The model of `trial` (or, for session-level nodes, of the session).
    pub fn of(s: &Session, trial: Option<&Trial>) -> ModelSpec {
        ModelSpec {
            source: s.file.model.source.clone(),
            variant: model_variant(s, trial),
            scaled: s.file.scale.enabled,
            registered: super::register::enabled(s),
            vertical_axis: s.file.events.vertical_axis,
        }
    }

    /// The upstream nodes loading it needs (the registered or the scaled model).
    pub fn deps(&self) -> Vec<NodeId> {
        if self.registered {
            vec![node("register", super::register::UNIT)]
        } else if self.scaled {
            vec![node("scale", super::scale::UNIT)]
        } else {
            vec![]
        }
    }

    /// The files loading it reads (the `.osim` source).
    pub fn files(&self, s: &Session) -> Vec<PathBuf> {
        if self.source.starts_with("builtin:") {
            vec![]
        } else {
            vec![s.resolve(Path::new(&self.source))]
        }
    }

    /// The unscaled source as a `gaitlab_opensim::load_model` spec (no variant).
    pub fn source_spec(&self, inp: &Inputs) -> Result<String, StageError> {
        if self.source.starts_with("builtin:") {
            Ok(self.source.clone())
        } else {
            Ok(inp.file(Path::new(&self.source))?.display().to_string())
        }
    }

    /// Load it: the registered model when `registered`, the scaled one when `scaled`, else the
    /// source; the variant on top.
    pub fn load(&self, inp: &Inputs) -> Result<body::Model, StageError> {
        let base = if self.registered {
            inp.path(&node("register", super::register::UNIT), super::register::MODEL_FILE)?
                .display()
                .to_string()
        } else if self.scaled {
            inp.path(&node("scale", super::scale::UNIT), super::scale::MODEL_FILE)?
                .display()
                .to_string()
        } else {
            self.source_spec(inp)?
        };
        let spec = if self.variant.is_empty() {
            base
        } else {
            format!("{base}?variant={}", self.variant)
        };
        gaitlab_opensim::load_model(&spec)
            .map(|(m, _)| m)
            .map_err(|e| StageError::input(format!("model {}: {e}", self.source)))
    }

    pub fn lab_to_model(&self, p: [f64; 3]) -> Vector3<f64> {
        lab_to_model(self.vertical_axis, p)
    }
}

/// The model variant of a trial: the `[model]` variant, plus `orthoses` (the KAFO segments'
/// mass, ankle/subtalar/MTP locked) when the trial's `device` lists orthoses and the variant
/// does not have them already. `None` (session-level stages): the `[model]` variant.
pub fn model_variant(s: &Session, trial: Option<&Trial>) -> String {
    let v = &s.file.model.variant;
    let base = if v.is_empty() || v == "none" {
        String::new()
    } else {
        v.clone()
    };
    let orth = trial.is_some_and(|t| t.devices().contains(&Device::Orthoses));
    if orth && !base.split('+').any(|p| p == "orthoses") {
        if base.is_empty() {
            "full+orthoses".into()
        } else {
            format!("{base}+orthoses")
        }
    } else {
        base
    }
}
