//! The tool setups (`ScaleTool`, `InverseKinematicsTool`, `InverseDynamicsTool`) as their
//! runners read them: [`ToolSetup`] answers one item at a time, so a runner meets a setup's
//! problems in the order in which it uses the items.

use super::scale::{scale_setup_parts, ScaleSetupParts};
use super::tasks::{parse_ik_task_set, IkTaskSet};
use crate::xml::{self, boolean, child, num, nums, resolve, text, Result, XmlError};
use gaitlab_body::Model;
use roxmltree::{Document, Node};
use std::path::{Path, PathBuf};

/// The `<model_file>` of a setup element, resolved against the setup file's folder.
fn model_file_path(setup: &Path, node: Node) -> Result<PathBuf> {
    let f = text(node, "model_file").ok_or_else(|| XmlError::setup(setup, "model_file", "missing or empty"))?;
    Ok(resolve(setup, f))
}

/// `<tag>` of `n`, resolved; when given, the file must exist.
pub(crate) fn optional_file(setup: &Path, n: Node, tag: &str) -> Result<Option<PathBuf>> {
    let Some(v) = text(n, tag) else {
        return Ok(None);
    };
    let p = resolve(setup, v);
    if !p.exists() {
        return Err(XmlError::setup(
            setup,
            tag,
            format!("file '{}' does not exist", p.display()),
        ));
    }
    Ok(Some(p))
}

fn required_file(setup: &Path, n: Node, tag: &str) -> Result<PathBuf> {
    optional_file(setup, n, tag)?.ok_or_else(|| XmlError::setup(setup, tag, "missing or empty"))
}

/// `<time_range>` of a setup element: all time when absent.
pub(crate) fn time_range(setup: &Path, n: Node) -> Result<[f64; 2]> {
    match nums(setup, n, "time_range")? {
        None => Ok([f64::NEG_INFINITY, f64::INFINITY]),
        Some(v) if v.len() == 2 => Ok([v[0], v[1]]),
        Some(v) => Err(XmlError::setup(
            setup,
            "time_range",
            format!("needs 2 numbers, got {}", v.len()),
        )),
    }
}

fn opt_out(setup: &Path, n: Node, tag: &str) -> Option<PathBuf> {
    text(n, tag).map(|p| resolve(setup, p))
}

/// A parsed tool setup file. Every path it names resolves against the file's folder (OpenSim
/// changes the working directory there).
pub struct ToolSetup<'a> {
    file: &'a Path,
    doc: Document<'a>,
}

impl<'a> ToolSetup<'a> {
    /// Parse `text`, the content of the setup file `file` (see [`xml::read_text`]).
    pub fn parse(file: &'a Path, text: &'a str) -> Result<Self> {
        Ok(ToolSetup {
            file,
            doc: xml::parse(file, text)?,
        })
    }

    /// The setup file.
    pub fn file(&self) -> &Path {
        self.file
    }

    fn tool(&self) -> Node<'_, 'a> {
        xml::top(&self.doc)
    }

    /// The tool's `name` attribute, or `default`.
    pub fn name(&self, default: &str) -> String {
        self.tool().attribute("name").unwrap_or(default).to_string()
    }

    /// Import the `.osim` model `path` named by the setup's `<model_file>` (the error names
    /// the setup file when the model file is missing).
    pub fn read_model(&self, path: &Path) -> Result<Model> {
        if !path.exists() {
            return Err(XmlError::setup(
                self.file,
                "model_file",
                format!("model file '{}' does not exist", path.display()),
            ));
        }
        let (def, _warn) = crate::osim::read_osim(path).map_err(|e| XmlError::model(path, e))?;
        Model::new(def).map_err(|e| XmlError::model(path, e))
    }

    // ------------------------------------------------------------------ IK and ID tools

    /// `<model_file>`.
    pub fn model_file(&self) -> Result<PathBuf> {
        model_file_path(self.file, self.tool())
    }

    /// `<time_range>`.
    pub fn time_range(&self) -> Result<[f64; 2]> {
        time_range(self.file, self.tool())
    }

    /// IK: `<marker_file>` (must exist).
    pub fn marker_file(&self) -> Result<PathBuf> {
        required_file(self.file, self.tool(), "marker_file")
    }

    /// IK: the `IKTaskSet` (empty when absent).
    pub fn ik_task_set(&self) -> Result<IkTaskSet> {
        match child(self.tool(), "IKTaskSet") {
            Some(n) => parse_ik_task_set(self.file, n),
            None => Ok(IkTaskSet::default()),
        }
    }

    /// IK: `<coordinate_file>` (values of `from_file` coordinate tasks).
    pub fn coordinate_file(&self) -> Option<PathBuf> {
        opt_out(self.file, self.tool(), "coordinate_file")
    }

    /// IK: `<accuracy>` (default 1e-5).
    pub fn accuracy(&self) -> Result<f64> {
        num(self.file, self.tool(), "accuracy", 1e-5)
    }

    /// IK: `<output_motion_file>` (default `ik_output.mot`).
    pub fn output_motion_file(&self) -> PathBuf {
        resolve(
            self.file,
            text(self.tool(), "output_motion_file").unwrap_or("ik_output.mot"),
        )
    }

    /// IK: where the marker errors go when `<report_errors>` (default true):
    /// `<results_directory>` (default: the folder of `motion_file`)`/<name>_ik_marker_errors.sto`.
    pub fn marker_errors_file(&self, motion_file: &Path) -> Option<PathBuf> {
        let tool = self.tool();
        if !boolean(tool, "report_errors", true) {
            return None;
        }
        let dir = text(tool, "results_directory")
            .map(|d| resolve(self.file, d))
            .unwrap_or_else(|| motion_file.parent().unwrap_or(Path::new(".")).to_path_buf());
        let name = tool.attribute("name").unwrap_or("ik");
        Some(dir.join(format!("{name}_ik_marker_errors.sto")))
    }

    /// ID: `<coordinates_file>` (must exist).
    pub fn coordinates_file(&self) -> Result<PathBuf> {
        required_file(self.file, self.tool(), "coordinates_file")
    }

    /// ID: `<external_loads_file>` (must exist when given).
    pub fn external_loads_file(&self) -> Result<Option<PathBuf>> {
        optional_file(self.file, self.tool(), "external_loads_file")
    }

    /// ID: `<lowpass_cutoff_frequency_for_coordinates>` (Hz; default -1, no filtering).
    pub fn lowpass_cutoff_hz(&self) -> Result<f64> {
        num(self.file, self.tool(), "lowpass_cutoff_frequency_for_coordinates", -1.0)
    }

    /// ID: `<results_directory>` (default: the setup's folder)`/<output_gen_force_file>`
    /// (default `inverse_dynamics.sto`; `.sto` added when it has no extension).
    pub fn output_gen_force_file(&self) -> PathBuf {
        let tool = self.tool();
        let dir = text(tool, "results_directory")
            .map(|d| resolve(self.file, d))
            .unwrap_or_else(|| resolve(self.file, "."));
        let mut out = dir.join(text(tool, "output_gen_force_file").unwrap_or("inverse_dynamics.sto"));
        if out.extension().is_none() {
            out.set_extension("sto");
        }
        out
    }

    // ------------------------------------------------------------------ Scale tool

    /// Scale: `<mass>` (kg; default -1).
    pub fn mass(&self) -> Result<f64> {
        num(self.file, self.tool(), "mass", -1.0)
    }

    /// Scale: `GenericModelMaker/model_file` (must exist).
    pub fn generic_model_file(&self) -> Result<PathBuf> {
        let gmm = child(self.tool(), "GenericModelMaker")
            .ok_or_else(|| XmlError::setup(self.file, "GenericModelMaker", "missing"))?;
        let model_path = model_file_path(self.file, gmm)?;
        if !model_path.exists() {
            return Err(XmlError::setup(
                self.file,
                "model_file",
                format!("model file '{}' does not exist", model_path.display()),
            ));
        }
        Ok(model_path)
    }

    /// Scale: the parts that do not depend on the model and marker files.
    pub fn scale_parts(&self) -> Result<ScaleSetupParts> {
        scale_setup_parts(self.file, self.tool())
    }

    fn applied(&self, tag: &str) -> Option<Node<'_, 'a>> {
        child(self.tool(), tag).filter(|m| boolean(*m, "apply", true))
    }

    /// Scale: `ModelScaler/marker_file` (must exist when given); None without an applied
    /// `ModelScaler`.
    pub fn scaler_marker_file(&self) -> Result<Option<PathBuf>> {
        match self.applied("ModelScaler") {
            Some(ms) => optional_file(self.file, ms, "marker_file"),
            None => Ok(None),
        }
    }

    /// Scale: an output file of the applied `ModelScaler` (`output_model_file`,
    /// `output_scale_file`).
    pub fn scaler_output(&self, tag: &str) -> Option<PathBuf> {
        opt_out(self.file, self.applied("ModelScaler")?, tag)
    }

    /// Scale: `MarkerPlacer/marker_file` (must exist).
    pub fn placer_marker_file(&self) -> Result<PathBuf> {
        let mp = self
            .applied("MarkerPlacer")
            .ok_or_else(|| XmlError::setup(self.file, "MarkerPlacer", "missing"))?;
        required_file(self.file, mp, "marker_file")
    }

    /// Scale: an output file of the applied `MarkerPlacer` (`output_model_file`,
    /// `output_motion_file`, `output_marker_file`).
    pub fn placer_output(&self, tag: &str) -> Option<PathBuf> {
        opt_out(self.file, self.applied("MarkerPlacer")?, tag)
    }
}
