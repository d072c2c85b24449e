//! OpenSim drop-in entry points: read a tool's setup XML (through `gaitlab_opensim::setup`;
//! paths relative to the setup file's folder, as OpenSim resolves them), run, and write
//! OpenSim-format outputs.

use crate::error::{FitError, Result};
use crate::filter::Series;
use crate::gcv::GcvSpline;
use crate::id::{inverse_dynamics_trial, ExternalLoadsData, IdOptions, IdResult};
use crate::ik::{inverse_kinematics, CoordinateTarget, CoordinateTask, IkOptions, IkResult, MarkerFrames, MarkerTask};
use crate::io;
use crate::modelinfo::{motion_types, OsimMotion};
use gaitlab_body::Model;
use gaitlab_opensim::setup::{parse_external_loads, CoordinateTaskSpec, MarkerTaskSpec, ToolSetup, ValueType};
use gaitlab_opensim::{osim, xml};
use std::path::{Path, PathBuf};

/// The solver's marker tasks of a parsed task set.
pub fn marker_tasks(specs: &[MarkerTaskSpec]) -> Vec<MarkerTask> {
    specs
        .iter()
        .map(|t| MarkerTask {
            name: t.name.clone(),
            weight: t.weight,
        })
        .collect()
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
    let tool = ToolSetup::parse(setup, &txt)?;
    let model_path = tool.model_file()?;
    let model = tool.read_model(&model_path)?;
    let trc = tool.marker_file()?;
    let tasks = tool.ik_task_set()?;
    let coord_file = tool.coordinate_file();
    let range = tool.time_range()?;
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
    let acc = tool.accuracy()?;
    let _ = acc; // we always converge tighter than OpenSim's accuracy
    let t = std::time::Instant::now();
    let result = inverse_kinematics(
        &model,
        &data,
        &marker_tasks(&tasks.markers),
        &ctasks,
        frames,
        IkOptions::default(),
        None,
    )?;
    let wall_s = t.elapsed().as_secs_f64();
    let motion_file = tool.output_motion_file();
    io::write_ik_motion(&motion_file, &model, &result)?;
    let errors_file = match tool.marker_errors_file(&motion_file) {
        Some(p) => {
            io::write_ik_marker_errors(&p, &result)?;
            Some(p)
        }
        None => None,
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

/// Read an OpenSim `ExternalLoads` XML (`gaitlab_opensim::setup::parse_external_loads`) and
/// its data file (`<datafile>`, relative to the XML).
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
    let tool = ToolSetup::parse(setup, &txt)?;
    let model_path = tool.model_file()?;
    let model = tool.read_model(&model_path)?;
    let coords_path = tool.coordinates_file()?;
    let loads = match tool.external_loads_file()? {
        Some(p) => Some(read_external_loads(&p)?),
        None => None,
    };
    let (coords, deg) = io::read_series(&coords_path)?;
    let opts = IdOptions {
        lowpass_hz: tool.lowpass_cutoff_hz()?,
        time_range: tool.time_range()?,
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
    let out = tool.output_gen_force_file();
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

use crate::scale::{self, MeasurementReport, PlacementSettings};
use gaitlab_body::{MarkerDef, ModelDef};
use gaitlab_opensim::setup::{marker_set_xml, read_marker_set, scale_set_xml, ScaleFactors, ScalingStep};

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

/// Run an OpenSim `ScaleTool` setup file: generic model (+ marker set), `ModelScaler`,
/// `MarkerPlacer`; writes the scaled model(s), the scale set and the static pose.
pub fn run_scale_setup(setup: &Path) -> Result<ScaleSummary> {
    run_scale_setup_with(setup, false)
}

/// [`run_scale_setup`] with optional left/right symmetry of the measured factors (thesis).
pub fn run_scale_setup_with(setup: &Path, symmetric: bool) -> Result<ScaleSummary> {
    let t = std::time::Instant::now();
    let txt = xml::read_text(setup)?;
    let tool = ToolSetup::parse(setup, &txt)?;
    let name = tool.name("scaled");
    let mass = tool.mass()?;
    let model_path = tool.generic_model_file()?;
    let generic_xml = xml::read_text(&model_path)?;
    let (mut def, _w) = osim::parse_osim(&generic_xml).map_err(|e| FitError::model(&model_path, e))?;
    let parts = tool.scale_parts()?;
    if let Some(p) = &parts.marker_set_file {
        update_marker_set(&mut def, &read_marker_set(p)?);
    }
    let generic = Model::new(def.clone()).map_err(|e| FitError::model(&model_path, e))?;
    let mut outputs = vec![];
    let mut factors: ScaleFactors = generic.body_names().iter().map(|b| (b.to_string(), [1.0; 3])).collect();
    let mut reports = vec![];
    let mut scaled = def.clone();
    if let Some(mut settings) = parts.scaler {
        settings.symmetric = symmetric;
        let data = match tool.scaler_marker_file()? {
            Some(p) => Some(MarkerFrames::read_trc(&p)?),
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
        if let Some(p) = tool.scaler_output("output_model_file") {
            std::fs::write(
                &p,
                osim::scaled_osim_xml(&generic_xml, &scaled, &factors, &name, &model_path)?,
            )
            .map_err(|e| FitError::io(&p, e))?;
            outputs.push(p);
        }
        if let Some(p) = tool.scaler_output("output_scale_file") {
            let segs = osim::physical_frames(&generic_xml);
            std::fs::write(&p, scale_set_xml(&segs, &factors)).map_err(|e| FitError::io(&p, e))?;
            outputs.push(p);
        }
    }
    let scaled_only = scaled.clone();
    let mut placement = None;
    let mut final_def = scaled.clone();
    if let Some(placer) = parts.placer {
        let p = tool.placer_marker_file()?;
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
            markers: marker_tasks(&tasks.markers),
            coordinates: coords,
            move_markers: placer.move_markers,
            method: crate::ik::IkMethod::OpensimAssembler { accuracy: 1e-4 },
        };
        let pl = scale::place_markers(&scaled, &data, &settings)?;
        final_def = pl.def.clone();
        if let Some(out) = tool.placer_output("output_model_file") {
            std::fs::write(
                &out,
                osim::scaled_osim_xml(&generic_xml, &final_def, &factors, &name, &model_path)?,
            )
            .map_err(|e| FitError::io(&out, e))?;
            outputs.push(out);
        }
        if let Some(out) = tool.placer_output("output_motion_file") {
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
        if let Some(out) = tool.placer_output("output_marker_file") {
            std::fs::write(&out, marker_set_xml(&final_def.markers)).map_err(|e| FitError::io(&out, e))?;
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
