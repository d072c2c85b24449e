//! OpenSim drop-in entry points: read a tool's setup XML (paths relative to the setup file's
//! folder, as OpenSim resolves them), run, and write OpenSim-format outputs.

use crate::error::{FitError, Result};
use crate::filter::Series;
use crate::gcv::GcvSpline;
use crate::id::{inverse_dynamics_trial, ExternalForceDef, ExternalLoadsData, IdOptions, IdResult};
use crate::ik::{inverse_kinematics, CoordinateTarget, CoordinateTask, IkOptions, IkResult, MarkerFrames, MarkerTask};
use crate::io;
use crate::modelinfo::{motion_types, OsimMotion};
use crate::xml::{self, boolean, child, num, nums, objects, resolve, text};
use gaitlab_body::Model;
use roxmltree::Node;
use std::path::{Path, PathBuf};

/// How an IK coordinate task gets its target (OpenSim `IKCoordinateTask::value_type`).
#[derive(Debug, Clone, PartialEq)]
pub enum ValueType {
    DefaultValue,
    ManualValue(f64),
    FromFile,
}

/// A parsed `IKCoordinateTask`.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateTaskSpec {
    pub name: String,
    pub weight: f64,
    pub value: ValueType,
}

/// A parsed `IKTaskSet` (only tasks with `apply` true).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IkTaskSet {
    pub markers: Vec<MarkerTask>,
    pub coordinates: Vec<CoordinateTaskSpec>,
}

/// Parse an `IKTaskSet` element (inline objects, or `file="..."` relative to `file`'s folder).
pub fn parse_ik_task_set(file: &Path, n: Node) -> Result<IkTaskSet> {
    if let Some(f) = n.attribute("file") {
        let p = resolve(file, f);
        let txt = xml::read_text(&p)?;
        let doc = xml::parse(&p, &txt)?;
        let root = xml::top(&doc);
        let set = if root.tag_name().name() == "IKTaskSet" {
            root
        } else {
            child(root, "IKTaskSet").unwrap_or(root)
        };
        return parse_ik_task_set(&p, set);
    }
    let mut out = IkTaskSet::default();
    for t in objects(n) {
        let name = t.attribute("name").unwrap_or("").to_string();
        let apply = boolean(t, "apply", true);
        let weight = num(file, t, "weight", 1.0)?;
        if !apply {
            continue;
        }
        match t.tag_name().name() {
            "IKMarkerTask" => out.markers.push(MarkerTask { name, weight }),
            "IKCoordinateTask" => {
                let v = match text(t, "value_type").unwrap_or("default_value") {
                    "default_value" => ValueType::DefaultValue,
                    "manual_value" => ValueType::ManualValue(num(file, t, "value", 0.0)?),
                    "from_file" => ValueType::FromFile,
                    other => {
                        return Err(FitError::setup(
                            file,
                            "value_type",
                            format!("task '{name}': unknown value_type '{other}'"),
                        ))
                    }
                };
                out.coordinates.push(CoordinateTaskSpec { name, weight, value: v });
            }
            other => {
                return Err(FitError::setup(
                    file,
                    other,
                    format!("unknown IK task type for '{name}'"),
                ))
            }
        }
    }
    Ok(out)
}

/// The `<model_file>` of a setup element, resolved against the setup file's folder.
fn model_file_path(setup: &Path, node: Node) -> Result<PathBuf> {
    let f = text(node, "model_file").ok_or_else(|| FitError::setup(setup, "model_file", "missing or empty"))?;
    Ok(resolve(setup, f))
}

/// Load an `.osim` model (error names the setup file and item when missing).
pub fn load_model(setup: &Path, item: &str, path: &Path) -> Result<Model> {
    if !path.exists() {
        return Err(FitError::setup(
            setup,
            item,
            format!("model file '{}' does not exist", path.display()),
        ));
    }
    let (def, _warn) = gaitlab_opensim::osim::read_osim(path).map_err(|e| FitError::model(path, e))?;
    Model::new(def).map_err(|e| FitError::model(path, e))
}

fn required_file(setup: &Path, n: Node, tag: &str) -> Result<PathBuf> {
    let v = text(n, tag).ok_or_else(|| FitError::setup(setup, tag, "missing or empty"))?;
    let p = resolve(setup, v);
    if !p.exists() {
        return Err(FitError::setup(
            setup,
            tag,
            format!("file '{}' does not exist", p.display()),
        ));
    }
    Ok(p)
}

fn time_range(setup: &Path, n: Node) -> Result<[f64; 2]> {
    match nums(setup, n, "time_range")? {
        None => Ok([f64::NEG_INFINITY, f64::INFINITY]),
        Some(v) if v.len() == 2 => Ok([v[0], v[1]]),
        Some(v) => Err(FitError::setup(
            setup,
            "time_range",
            format!("needs 2 numbers, got {}", v.len()),
        )),
    }
}

/// Build coordinate tasks for frames with times `times` (from_file values from `coord_file`).
pub fn coordinate_tasks(
    model: &Model,
    specs: &[CoordinateTaskSpec],
    coord_file: Option<&Path>,
    times: &[f64],
    setup: &Path,
) -> Result<Vec<CoordinateTask>> {
    let mut file: Option<(Series, bool)> = None;
    let mut out = vec![];
    let mt = motion_types(model);
    for s in specs {
        let ci = match model.coordinate_index(&s.name) {
            Some(c) => c,
            None => {
                return Err(FitError::setup(
                    setup,
                    "IKCoordinateTask",
                    format!("coordinate '{}' is not in the model", s.name),
                ))
            }
        };
        let target = match &s.value {
            ValueType::DefaultValue => CoordinateTarget::Default,
            ValueType::ManualValue(v) => CoordinateTarget::Value(*v),
            ValueType::FromFile => {
                let p = coord_file.ok_or_else(|| {
                    FitError::setup(
                        setup,
                        "coordinate_file",
                        format!("task '{}' is from_file but no coordinate file is given", s.name),
                    )
                })?;
                if file.is_none() {
                    file = Some(io::read_series(p)?);
                }
                let (ser, deg) = file.as_ref().unwrap();
                let col = ser.col(&s.name).ok_or_else(|| {
                    FitError::data(p, &s.name, "coordinate of an IK task is not in the coordinate file")
                })?;
                let conv = if *deg && mt[ci] == OsimMotion::Rotational {
                    std::f64::consts::PI / 180.0
                } else {
                    1.0
                };
                let y: Vec<f64> = col.iter().map(|v| v * conv).collect();
                let sp = GcvSpline::new(5, &ser.time, &y).map_err(|e| FitError::data(p, &s.name, e))?;
                CoordinateTarget::Trajectory(times.iter().map(|&t| sp.eval(0, t)).collect())
            }
        };
        out.push(CoordinateTask {
            name: s.name.clone(),
            weight: s.weight,
            target,
        });
    }
    Ok(out)
}

/// Outcome of [`run_ik_setup`].
#[derive(Debug, Clone)]
pub struct IkSummary {
    pub result: IkResult,
    pub motion_file: PathBuf,
    pub errors_file: Option<PathBuf>,
    /// Trial marker RMS (RMS of per-frame RMS) and max (m).
    pub marker_rms: f64,
    pub marker_max: f64,
    /// Worst markers: (name, mean error, max error), worst first.
    pub worst_markers: Vec<(String, f64, f64)>,
    pub wall_s: f64,
}

/// Run an OpenSim `InverseKinematicsTool` setup file.
pub fn run_ik_setup(setup: &Path) -> Result<IkSummary> {
    let txt = xml::read_text(setup)?;
    let doc = xml::parse(setup, &txt)?;
    let tool = xml::top(&doc);
    let model_path = model_file_path(setup, tool)?;
    let model = load_model(setup, "model_file", &model_path)?;
    let trc = required_file(setup, tool, "marker_file")?;
    let tasks = match child(tool, "IKTaskSet") {
        Some(n) => parse_ik_task_set(setup, n)?,
        None => IkTaskSet::default(),
    };
    let coord_file = text(tool, "coordinate_file").map(|c| resolve(setup, c));
    let range = time_range(setup, tool)?;
    let data = MarkerFrames::read_trc(&trc)?;
    for m in &tasks.markers {
        if model.marker_index(&m.name).is_none() {
            return Err(FitError::data(
                &model_path,
                &m.name,
                format!("marker of the IK task set in '{}' is not in the model", setup.display()),
            ));
        }
        if data.index_of(&m.name).is_none() {
            return Err(FitError::data(
                &trc,
                &m.name,
                format!(
                    "marker of the IK task set in '{}' is not in the marker file",
                    setup.display()
                ),
            ));
        }
    }
    let frames = data.frame_range(range)?;
    let times: Vec<f64> = data.times[frames.0..=frames.1].to_vec();
    let ctasks = coordinate_tasks(&model, &tasks.coordinates, coord_file.as_deref(), &times, setup)?;
    let acc = num(setup, tool, "accuracy", 1e-5)?;
    let _ = acc; // we always converge tighter than OpenSim's accuracy
    let t = std::time::Instant::now();
    let result = inverse_kinematics(
        &model,
        &data,
        &tasks.markers,
        &ctasks,
        frames,
        IkOptions::default(),
        None,
    )?;
    let wall_s = t.elapsed().as_secs_f64();
    let out = text(tool, "output_motion_file").unwrap_or("ik_output.mot");
    let motion_file = resolve(setup, out);
    io::write_ik_motion(&motion_file, &model, &result)?;
    let errors_file = if boolean(tool, "report_errors", true) {
        let dir = text(tool, "results_directory")
            .map(|d| resolve(setup, d))
            .unwrap_or_else(|| motion_file.parent().unwrap_or(Path::new(".")).to_path_buf());
        let name = tool.attribute("name").unwrap_or("ik");
        let p = dir.join(format!("{name}_ik_marker_errors.sto"));
        io::write_ik_marker_errors(&p, &result)?;
        Some(p)
    } else {
        None
    };
    let (marker_rms, marker_max) = result.summary();
    let worst_markers = result.worst_markers().into_iter().take(5).collect();
    Ok(IkSummary {
        result,
        motion_file,
        errors_file,
        marker_rms,
        marker_max,
        worst_markers,
        wall_s,
    })
}

/// The one ExternalLoads parser: the enabled `ExternalForce` definitions of an OpenSim
/// `ExternalLoads` XML and its data file (`<datafile>`, resolved against the XML's folder;
/// `None` when missing or empty). [`read_external_loads`] also reads the data.
pub fn parse_external_loads(path: &Path) -> Result<(Vec<ExternalForceDef>, Option<PathBuf>)> {
    let txt = xml::read_text(path)?;
    let doc = xml::parse(path, &txt)?;
    let el = xml::top(&doc);
    if el.tag_name().name() != "ExternalLoads" {
        return Err(FitError::setup(
            path,
            el.tag_name().name(),
            "expected an <ExternalLoads> document",
        ));
    }
    let mut forces = vec![];
    for f in objects(el) {
        if f.tag_name().name() != "ExternalForce" {
            return Err(FitError::setup(
                path,
                f.tag_name().name(),
                "only ExternalForce loads are supported",
            ));
        }
        if boolean(f, "isDisabled", false) || !boolean(f, "appliesForce", true) {
            continue;
        }
        let name = f.attribute("name").unwrap_or("").to_string();
        let g = |t: &str, d: &str| text(f, t).unwrap_or(d).to_string();
        let body = text(f, "applied_to_body")
            .ok_or_else(|| FitError::setup(path, "applied_to_body", format!("ExternalForce '{name}' has none")))?;
        forces.push(ExternalForceDef {
            name: name.clone(),
            applied_to_body: body.to_string(),
            force_expressed_in_body: g("force_expressed_in_body", "ground"),
            point_expressed_in_body: g("point_expressed_in_body", "ground"),
            force_identifier: g("force_identifier", ""),
            point_identifier: g("point_identifier", ""),
            torque_identifier: g("torque_identifier", ""),
        });
    }
    let data_file = text(el, "datafile").map(|d| resolve(path, d));
    Ok((forces, data_file))
}

/// Read an OpenSim `ExternalLoads` XML and its data file (`<datafile>`, relative to the XML).
pub fn read_external_loads(path: &Path) -> Result<ExternalLoadsData> {
    let (forces, data_file) = parse_external_loads(path)?;
    let dp = data_file.ok_or_else(|| FitError::setup(path, "datafile", "missing or empty"))?;
    if !dp.exists() {
        return Err(FitError::setup(
            path,
            "datafile",
            format!("file '{}' does not exist", dp.display()),
        ));
    }
    let (series, _) = io::read_series(&dp)?;
    ExternalLoadsData::new(forces, &series, &dp)
}

/// Outcome of [`run_id_setup`].
#[derive(Debug, Clone)]
pub struct IdSummary {
    pub result: IdResult,
    pub output_file: PathBuf,
    /// RMS of each floating-base residual (label, value).
    pub residual_rms: Vec<(String, f64)>,
    pub wall_s: f64,
}

/// Run an OpenSim `InverseDynamicsTool` setup file.
pub fn run_id_setup(setup: &Path) -> Result<IdSummary> {
    let txt = xml::read_text(setup)?;
    let doc = xml::parse(setup, &txt)?;
    let tool = xml::top(&doc);
    let model_path = model_file_path(setup, tool)?;
    let model = load_model(setup, "model_file", &model_path)?;
    let coords_path = required_file(setup, tool, "coordinates_file")?;
    let loads = match text(tool, "external_loads_file") {
        Some(f) => {
            let p = resolve(setup, f);
            if !p.exists() {
                return Err(FitError::setup(
                    setup,
                    "external_loads_file",
                    format!("file '{}' does not exist", p.display()),
                ));
            }
            Some(read_external_loads(&p)?)
        }
        None => None,
    };
    let (coords, deg) = io::read_series(&coords_path)?;
    let opts = IdOptions {
        lowpass_hz: num(setup, tool, "lowpass_cutoff_frequency_for_coordinates", -1.0)?,
        time_range: time_range(setup, tool)?,
        simbody_hdot: true,
    };
    if let (Some(&c0), Some(&c1)) = (coords.time.first(), coords.time.last()) {
        if opts.time_range[0] > c1 || opts.time_range[1] < c0 {
            return Err(FitError::TimeRange {
                file: coords_path.clone(),
                requested: opts.time_range,
                available: [c0, c1],
            });
        }
    }
    let t = std::time::Instant::now();
    let result = inverse_dynamics_trial(&model, &coords, deg, loads.as_ref(), &opts)?;
    let wall_s = t.elapsed().as_secs_f64();
    let dir = text(tool, "results_directory")
        .map(|d| resolve(setup, d))
        .unwrap_or_else(|| resolve(setup, "."));
    let mut out = dir.join(text(tool, "output_gen_force_file").unwrap_or("inverse_dynamics.sto"));
    if out.extension().is_none() {
        out.set_extension("sto");
    }
    io::write_id(&out, &result)?;
    let residual_rms = result.residual_rms();
    Ok(IdSummary {
        result,
        output_file: out,
        residual_rms,
        wall_s,
    })
}

// ------------------------------------------------------------------------------------ scale

use crate::scale::{
    self, ManualScale, Measurement, MeasurementReport, PlacementSettings, ScaleFactors, ScaleSettings, ScalingStep,
};
use gaitlab_body::{MarkerDef, ModelDef};

/// Parse a set element that may be given inline or as `file="..."`.
fn with_file_set<T>(file: &Path, n: Node, tag: &str, f: impl Fn(&Path, Node) -> Result<T>) -> Result<T> {
    if let Some(a) = n.attribute("file") {
        let p = resolve(file, a);
        let txt = xml::read_text(&p)?;
        let doc = xml::parse(&p, &txt)?;
        let top = xml::top(&doc);
        let set = if top.tag_name().name() == tag {
            top
        } else {
            child(top, tag).unwrap_or(top)
        };
        return f(&p, set);
    }
    f(file, n)
}

/// Parse a `MeasurementSet`.
pub fn parse_measurement_set(file: &Path, n: Node) -> Result<Vec<Measurement>> {
    with_file_set(file, n, "MeasurementSet", |file, n| {
        let mut out = vec![];
        for m in objects(n).into_iter().filter(|m| m.tag_name().name() == "Measurement") {
            let name = m.attribute("name").unwrap_or("").to_string();
            let mut pairs = vec![];
            if let Some(ps) = child(m, "MarkerPairSet") {
                for p in objects(ps) {
                    let mk: Vec<String> = text(p, "markers")
                        .unwrap_or("")
                        .split_whitespace()
                        .map(String::from)
                        .collect();
                    if mk.len() != 2 {
                        return Err(FitError::setup(
                            file,
                            "markers",
                            format!("measurement '{name}': a marker pair needs 2 names"),
                        ));
                    }
                    pairs.push((mk[0].clone(), mk[1].clone()));
                }
            }
            let mut bodies = vec![];
            if let Some(bs) = child(m, "BodyScaleSet") {
                for b in objects(bs) {
                    let axes: Vec<usize> = text(b, "axes")
                        .unwrap_or("")
                        .split_whitespace()
                        .filter_map(|a| match a {
                            "X" | "x" => Some(0),
                            "Y" | "y" => Some(1),
                            "Z" | "z" => Some(2),
                            _ => None,
                        })
                        .collect();
                    bodies.push((b.attribute("name").unwrap_or("").to_string(), axes));
                }
            }
            out.push(Measurement {
                name,
                apply: boolean(m, "apply", true),
                marker_pairs: pairs,
                bodies,
            });
        }
        Ok(out)
    })
}

/// Parse a `ScaleSet` of manual scales.
pub fn parse_manual_scales(file: &Path, n: Node) -> Result<Vec<ManualScale>> {
    with_file_set(file, n, "ScaleSet", |file, n| {
        let mut out = vec![];
        for s in objects(n) {
            let seg = text(s, "segment").unwrap_or("").to_string();
            let v = nums(file, s, "scales")?.unwrap_or_default();
            if v.len() != 3 {
                return Err(FitError::setup(
                    file,
                    "scales",
                    format!("segment '{seg}' needs 3 factors"),
                ));
            }
            out.push(ManualScale {
                segment: seg,
                factors: [v[0], v[1], v[2]],
                apply: boolean(s, "apply", true),
            });
        }
        Ok(out)
    })
}

/// Parse an OpenSim `MarkerSet` file into marker definitions (body-attached markers).
pub fn read_marker_set(path: &Path) -> Result<Vec<MarkerDef>> {
    let txt = xml::read_text(path)?;
    let doc = xml::parse(path, &txt)?;
    let top = xml::top(&doc);
    let set = if top.tag_name().name() == "MarkerSet" {
        top
    } else {
        child(top, "MarkerSet").unwrap_or(top)
    };
    let mut out = vec![];
    for m in objects(set).into_iter().filter(|m| m.tag_name().name() == "Marker") {
        let name = m.attribute("name").unwrap_or("").to_string();
        let body = text(m, "socket_parent_frame")
            .or_else(|| text(m, "body"))
            .ok_or_else(|| FitError::setup(path, "body", format!("marker '{name}' has no parent")))?;
        let body = body.trim_end_matches('/').rsplit('/').next().unwrap_or("").to_string();
        let loc = nums(path, m, "location")?.unwrap_or_else(|| vec![0.0; 3]);
        if loc.len() != 3 {
            return Err(FitError::setup(
                path,
                "location",
                format!("marker '{name}' needs 3 numbers"),
            ));
        }
        out.push(MarkerDef {
            name,
            body,
            offset: nalgebra::Vector3::new(loc[0], loc[1], loc[2]),
            fixed: boolean(m, "fixed", false),
        });
    }
    Ok(out)
}

/// `Model::updateMarkerSet`: replace same-named markers, append the others.
pub fn update_marker_set(def: &mut ModelDef, markers: &[MarkerDef]) {
    for m in markers {
        match def.markers.iter_mut().find(|x| x.name == m.name) {
            Some(x) => *x = m.clone(),
            None => def.markers.push(m.clone()),
        }
    }
}

/// Outcome of [`run_scale_setup`].
#[derive(Debug, Clone)]
pub struct ScaleSummary {
    /// Body scale factors used.
    pub factors: ScaleFactors,
    pub measurements: Vec<MeasurementReport>,
    /// Scaled (and, when the marker placer ran, marker-placed) model description.
    pub model: ModelDef,
    /// Model after scaling only.
    pub scaled_only: ModelDef,
    /// Static pose (all model coordinates, rad/m) and its marker errors, when placed.
    pub static_pose: Option<scale::Placement>,
    /// Files written.
    pub outputs: Vec<PathBuf>,
    pub wall_s: f64,
}

fn opt_out(setup: &Path, n: Node, tag: &str) -> Option<PathBuf> {
    text(n, tag).map(|p| resolve(setup, p))
}

/// Run an OpenSim `ScaleTool` setup file: generic model (+ marker set), `ModelScaler`,
/// `MarkerPlacer`; writes the scaled model(s), the scale set and the static pose.
pub fn run_scale_setup(setup: &Path) -> Result<ScaleSummary> {
    run_scale_setup_with(setup, false)
}

/// [`run_scale_setup`] with optional left/right symmetry of the measured factors (thesis).
pub fn run_scale_setup_with(setup: &Path, symmetric: bool) -> Result<ScaleSummary> {
    let t = std::time::Instant::now();
    let txt = xml::read_text(setup)?;
    let doc = xml::parse(setup, &txt)?;
    let tool = xml::top(&doc);
    let name = tool.attribute("name").unwrap_or("scaled").to_string();
    let mass = num(setup, tool, "mass", -1.0)?;
    let gmm = child(tool, "GenericModelMaker").ok_or_else(|| FitError::setup(setup, "GenericModelMaker", "missing"))?;
    let model_path = model_file_path(setup, gmm)?;
    if !model_path.exists() {
        return Err(FitError::setup(
            setup,
            "model_file",
            format!("model file '{}' does not exist", model_path.display()),
        ));
    }
    let generic_xml = xml::read_text(&model_path)?;
    let (mut def, _w) = gaitlab_opensim::osim::parse_osim(&generic_xml).map_err(|e| FitError::model(&model_path, e))?;
    let parts = scale_setup_parts(setup, tool)?;
    if let Some(p) = &parts.marker_set_file {
        update_marker_set(&mut def, &read_marker_set(p)?);
    }
    let generic = Model::new(def.clone()).map_err(|e| FitError::model(&model_path, e))?;
    let mut outputs = vec![];
    let mut factors: ScaleFactors = generic.body_names().iter().map(|b| (b.to_string(), [1.0; 3])).collect();
    let mut reports = vec![];
    let mut scaled = def.clone();
    let ms_node = child(tool, "ModelScaler").filter(|m| boolean(*m, "apply", true));
    if let (Some(ms), Some(mut settings)) = (ms_node, parts.scaler) {
        settings.symmetric = symmetric;
        let data = match text(ms, "marker_file") {
            Some(f) => {
                let p = resolve(setup, f);
                if !p.exists() {
                    return Err(FitError::setup(
                        setup,
                        "marker_file",
                        format!("file '{}' does not exist", p.display()),
                    ));
                }
                Some(MarkerFrames::read_trc(&p)?)
            }
            None => None,
        };
        let range = settings.time_range;
        let uses_meas =
            settings.order.contains(&ScalingStep::Measurements) && settings.measurements.iter().any(|m| m.apply);
        if uses_meas {
            let d = data.as_ref().ok_or_else(|| {
                FitError::setup(
                    setup,
                    "marker_file",
                    "measurements are used but no marker file is given",
                )
            })?;
            d.frame_range(range)?;
            scale::check_measurement_markers(&generic, &model_path, d, &settings.measurements)?;
        }
        let (f, r) = scale::compute_scale_factors(&generic, data.as_ref(), &settings)?;
        factors = f;
        reports = r;
        scaled = scale::scale_model_def(&def, &factors, settings.preserve_mass_distribution, mass);
        if let Some(p) = opt_out(setup, ms, "output_model_file") {
            std::fs::write(
                &p,
                crate::osim_out::scaled_osim_xml(&generic_xml, &scaled, &factors, &name, &model_path)?,
            )
            .map_err(|e| FitError::io(&p, e))?;
            outputs.push(p);
        }
        if let Some(p) = opt_out(setup, ms, "output_scale_file") {
            let segs = crate::osim_out::physical_frames(&generic_xml);
            std::fs::write(&p, scale::scale_set_xml(&segs, &factors)).map_err(|e| FitError::io(&p, e))?;
            outputs.push(p);
        }
    }
    let scaled_only = scaled.clone();
    let mut placement = None;
    let mut final_def = scaled.clone();
    let mp_node = child(tool, "MarkerPlacer").filter(|m| boolean(*m, "apply", true));
    if let (Some(mp), Some(placer)) = (mp_node, parts.placer) {
        let p = required_file(setup, mp, "marker_file")?;
        let data = MarkerFrames::read_trc(&p)?;
        let range = placer.time_range;
        data.frame_range(range)?;
        let tasks = placer.tasks;
        for m in &tasks.markers {
            if final_def.markers.iter().all(|x| x.name != m.name) {
                return Err(FitError::data(
                    &model_path,
                    &m.name,
                    format!(
                        "marker of the MarkerPlacer task set in '{}' is not in the model",
                        setup.display()
                    ),
                ));
            }
            if data.index_of(&m.name).is_none() {
                return Err(FitError::data(
                    &p,
                    &m.name,
                    format!(
                        "marker of the MarkerPlacer task set in '{}' is not in the marker file",
                        setup.display()
                    ),
                ));
            }
        }
        let smodel = Model::new(scaled.clone()).map_err(|e| FitError::model(&model_path, e))?;
        let t0 = range[0].max(data.times[0]);
        let coords = coordinate_tasks(
            &smodel,
            &tasks.coordinates,
            placer.coordinate_file.as_deref(),
            &[t0],
            setup,
        )?;
        let settings = PlacementSettings {
            time_range: range,
            markers: tasks.markers.clone(),
            coordinates: coords,
            move_markers: placer.move_markers,
            method: crate::ik::IkMethod::OpensimAssembler { accuracy: 1e-4 },
        };
        let pl = scale::place_markers(&scaled, &data, &settings)?;
        final_def = pl.def.clone();
        if let Some(out) = opt_out(setup, mp, "output_model_file") {
            std::fs::write(
                &out,
                crate::osim_out::scaled_osim_xml(&generic_xml, &final_def, &factors, &name, &model_path)?,
            )
            .map_err(|e| FitError::io(&out, e))?;
            outputs.push(out);
        }
        if let Some(out) = opt_out(setup, mp, "output_motion_file") {
            let m = Model::new(final_def.clone()).map_err(|e| FitError::model(&model_path, e))?;
            let mut names = vec![];
            let mut cols = vec![];
            for c in 0..m.n_coordinates() {
                let cd = m.coordinate(c);
                let jn = &m.joint_def(cd.joint).name;
                names.push(format!("/jointset/{jn}/{}/value", cd.def.name));
                cols.push(vec![pl.coordinates[c]]);
                names.push(format!("/jointset/{jn}/{}/speed", cd.def.name));
                cols.push(vec![0.0]);
            }
            io::write_series(
                &out,
                "static pose",
                Some(false),
                &[],
                &Series {
                    time: vec![pl.time],
                    names,
                    cols,
                },
            )?;
            outputs.push(out);
        }
        if let Some(out) = opt_out(setup, mp, "output_marker_file") {
            let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40600\">\n\t<MarkerSet name=\"markerset\">\n\t\t<objects>\n");
            for m in &final_def.markers {
                s.push_str(&format!(
                    "\t\t\t<Marker name=\"{}\">\n\t\t\t\t<socket_parent_frame>/bodyset/{}</socket_parent_frame>\n\t\t\t\t<location>{} {} {}</location>\n\t\t\t\t<fixed>{}</fixed>\n\t\t\t</Marker>\n",
                    m.name, m.body, m.offset.x, m.offset.y, m.offset.z, m.fixed
                ));
            }
            s.push_str("\t\t</objects>\n\t\t<groups />\n\t</MarkerSet>\n</OpenSimDocument>\n");
            std::fs::write(&out, s).map_err(|e| FitError::io(&out, e))?;
            outputs.push(out);
        }
        placement = Some(pl);
    }
    Ok(ScaleSummary {
        factors,
        measurements: reports,
        model: final_def,
        scaled_only,
        static_pose: placement,
        outputs,
        wall_s: t.elapsed().as_secs_f64(),
    })
}

/// The parts of an OpenSim `ScaleTool` setup that do not depend on its model and marker
/// files: what the pipeline's `scale` stage takes from a lab's existing setup (the session
/// gives the model and the static trial).
#[derive(Debug, Clone)]
pub struct ScaleSetupParts {
    /// `ModelScaler` (when applied): order, measurements, manual scales, time range,
    /// `preserve_mass_distribution`; `subject_mass` is the setup's `<mass>`.
    pub scaler: Option<ScaleSettings>,
    /// `MarkerPlacer` (when applied).
    pub placer: Option<PlacerParts>,
    /// `GenericModelMaker/marker_set_file`, resolved against the setup (must exist).
    pub marker_set_file: Option<PathBuf>,
}

/// `MarkerPlacer` settings of a setup.
#[derive(Debug, Clone)]
pub struct PlacerParts {
    pub tasks: IkTaskSet,
    pub time_range: [f64; 2],
    pub move_markers: bool,
    /// `coordinate_file` for `from_file` coordinate tasks, resolved against the setup.
    pub coordinate_file: Option<PathBuf>,
}

/// Read [`ScaleSetupParts`] from a `ScaleTool` setup file.
pub fn read_scale_setup_parts(setup: &Path) -> Result<ScaleSetupParts> {
    let txt = xml::read_text(setup)?;
    let doc = xml::parse(setup, &txt)?;
    scale_setup_parts(setup, xml::top(&doc))
}

/// [`read_scale_setup_parts`] on the setup's parsed `ScaleTool` element.
fn scale_setup_parts(setup: &Path, tool: Node) -> Result<ScaleSetupParts> {
    let mass = num(setup, tool, "mass", -1.0)?;
    let scaler = match child(tool, "ModelScaler").filter(|m| boolean(*m, "apply", true)) {
        Some(ms) => Some(ScaleSettings {
            order: scaling_order(setup, ms)?,
            measurements: match child(ms, "MeasurementSet") {
                Some(n) => parse_measurement_set(setup, n)?,
                None => vec![],
            },
            manual: match child(ms, "ScaleSet") {
                Some(n) => parse_manual_scales(setup, n)?,
                None => vec![],
            },
            time_range: time_range(setup, ms)?,
            preserve_mass_distribution: boolean(ms, "preserve_mass_distribution", false),
            subject_mass: mass,
            symmetric: false,
        }),
        None => None,
    };
    let placer = match child(tool, "MarkerPlacer").filter(|m| boolean(*m, "apply", true)) {
        Some(mp) => Some(PlacerParts {
            tasks: match child(mp, "IKTaskSet") {
                Some(n) => parse_ik_task_set(setup, n)?,
                None => IkTaskSet::default(),
            },
            time_range: time_range(setup, mp)?,
            move_markers: boolean(mp, "move_model_markers", true),
            coordinate_file: text(mp, "coordinate_file").map(|c| resolve(setup, c)),
        }),
        None => None,
    };
    let marker_set_file = match child(tool, "GenericModelMaker").and_then(|g| text(g, "marker_set_file")) {
        Some(ms) => {
            let p = resolve(setup, ms);
            if !p.exists() {
                return Err(FitError::setup(
                    setup,
                    "marker_set_file",
                    format!("file '{}' does not exist", p.display()),
                ));
            }
            Some(p)
        }
        None => None,
    };
    Ok(ScaleSetupParts {
        scaler,
        placer,
        marker_set_file,
    })
}

/// `ModelScaler/scaling_order`.
fn scaling_order(setup: &Path, ms: Node) -> Result<Vec<ScalingStep>> {
    text(ms, "scaling_order")
        .unwrap_or("")
        .split_whitespace()
        .map(|s| match s {
            "measurements" => Ok(ScalingStep::Measurements),
            "manualScale" => Ok(ScalingStep::ManualScale),
            o => Err(FitError::setup(
                setup,
                "scaling_order",
                format!("unknown step '{o}' (expected measurements or manualScale)"),
            )),
        })
        .collect()
}
