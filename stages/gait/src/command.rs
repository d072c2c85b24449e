//! `gaitlab track …`: OpenSim inputs → solve → `solution.sto` + `summary.json`.

use std::path::{Path, PathBuf};

use gaitlab_opensim::load_model;
use gaitlab_opensim::storage::{write_storage, Storage};
use gaitlab_table::Table;
use serde_json::json;

use crate::reference::{load_opensim_reference, LoadOptions};
use crate::track::{track, Formulation, Reduction, TrackConfig, TrackResult};
use crate::GaitError;

/// Arguments of `gaitlab track`.
#[derive(Debug, Clone)]
pub struct TrackArgs {
    /// `.osim` path or `builtin:…` spec (see `gaitlab_opensim::load_model`).
    pub model: String,
    /// Coordinates `.mot`/`.sto` (e.g. IK output).
    pub coordinates: PathBuf,
    /// ExternalLoads `.xml` (its `<datafile>` names the GRF `.mot`, relative to the XML).
    pub loads: PathBuf,
    /// Explicit GRF `.mot` overriding the XML's datafile.
    pub grf: Option<PathBuf>,
    pub start: f64,
    pub end: f64,
    /// `A1` … `D2` (default D2).
    pub formulation: String,
    /// Mesh intervals (default 50).
    pub nodes: Option<usize>,
    /// `full` (default) or `half`.
    pub residual_reduction: String,
    /// Threads evaluating the collocation points (1 = serial; bit-identical results).
    pub threads: usize,
    pub out: PathBuf,
}

/// What `run_track_command` reports (also written as `summary.json`).
#[derive(Debug, Clone)]
pub struct TrackSummary {
    pub json: serde_json::Value,
    pub result: TrackResult,
}

/// Load, solve, write `DIR/solution.sto` and `DIR/summary.json`. A failed solve still writes
/// both (with `status = "failed"`) and returns `Ok`; callers must check `result.converged`.
pub fn run_track_command(args: &TrackArgs) -> Result<TrackSummary, GaitError> {
    let (model, _warn) = load_model(&args.model).map_err(|e| GaitError::Body(e.to_string()))?;
    let reference = load_opensim_reference(
        &model,
        &args.coordinates,
        Some(&args.loads),
        args.grf.as_deref(),
        args.start,
        args.end,
        &LoadOptions::default(),
    )?;
    let mut cfg = TrackConfig {
        formulation: Formulation::parse(&args.formulation)?,
        ..TrackConfig::default()
    };
    cfg.reduction = Reduction::parse(&args.residual_reduction)?;
    if let Some(n) = args.nodes {
        cfg.intervals = n;
    }
    cfg.threads = args.threads.max(1);
    let result = track(&model, &reference, &cfg)?;
    let json = write_outputs(&result, &args.out)?;
    Ok(TrackSummary { json, result })
}

/// Summary JSON of a result.
pub fn summary_json(r: &TrackResult) -> serde_json::Value {
    let status = if r.converged {
        "converged".to_string()
    } else {
        "failed".to_string()
    };
    json!({
        "formulation": r.formulation,
        "status": status,
        "solver_status": r.status,
        "iterations": r.iterations,
        "solve_s": r.solve_s,
        "total_s": r.total_s,
        "objective": r.objective,
        "n_variables": r.n_variables,
        "n_nodes": r.time.len(),
        "t0": r.time.first(),
        "tf": r.time.last(),
        "residual_rms_before": r.residual_rms_before,
        "residual_rms_after": r.residual_rms_after,
        "residual_reduction_percent_mean": r.mean_reduction_percent(),
        "rmse_deg_mean": r.rmse_deg_mean,
        "rmse_cm_mean": r.rmse_cm_mean,
        "rmse_marker_cm_mean": r.rmse_marker_cm_mean,
        "rmse_grf_n_mean": r.rmse_grf_n_mean,
        "rmse_grm_nm_mean": r.rmse_grm_nm_mean,
        "rmse_per_dof": r.dof_names.iter().zip(&r.rmse_dof).map(|(n, v)| (n.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
    })
}

/// The solution as a table: time, q, q̇ (`_u`), q̈ (`_udot`), τ (`_residual` for the six pelvis
/// DOFs, `_moment` otherwise), ground reactions per body (`<body>_grf_force_x` … `moment_z`,
/// force and moment about the body origin, ground frame). SI units.
pub fn solution_table(r: &TrackResult) -> Result<Table, GaitError> {
    let io = |e: gaitlab_table::TableError| GaitError::Io(format!("{e:?}"));
    let mut t = Table::new();
    t.push("time_s", r.time.clone()).map_err(io)?;
    for (i, n) in r.dof_names.iter().enumerate() {
        t.push(n.to_string(), r.q[i].clone()).map_err(io)?;
    }
    for (i, n) in r.dof_names.iter().enumerate() {
        t.push(format!("{n}_u"), r.qd[i].clone()).map_err(io)?;
    }
    for (i, n) in r.dof_names.iter().enumerate() {
        t.push(format!("{n}_udot"), r.qdd[i].clone()).map_err(io)?;
    }
    for (i, n) in r.dof_names.iter().enumerate() {
        let suffix = if i < 6 { "residual" } else { "moment" };
        t.push(format!("{n}_{suffix}"), r.tau[i].clone()).map_err(io)?;
    }
    for (f, b) in r.grf_bodies.iter().enumerate() {
        for (c, l) in ["force_x", "force_y", "force_z", "moment_x", "moment_y", "moment_z"]
            .iter()
            .enumerate()
        {
            t.push(format!("{b}_grf_{l}"), r.grf[f].iter().map(|w| w[c]).collect())
                .map_err(io)?;
        }
    }
    Ok(t)
}

/// The motion of a [`solution_table`] back as a [`TrackResult`] (time, q, q̇, q̈, τ and the
/// ground reactions of `grf_bodies`; the figures are zero and the status `from table`): the
/// warm start of a later solve on the same model.
pub fn solution_from_table(t: &Table, dof_names: &[String], grf_bodies: &[String]) -> Result<TrackResult, GaitError> {
    let col = |n: &str| -> Result<Vec<f64>, GaitError> {
        t.get(n)
            .map(|c| c.to_vec())
            .ok_or_else(|| GaitError::Input(format!("solution table: no column '{n}'")))
    };
    let time = col("time_s")?;
    let per = |suffix: &str| -> Result<Vec<Vec<f64>>, GaitError> {
        dof_names.iter().map(|n| col(&format!("{n}{suffix}"))).collect()
    };
    let tau = dof_names
        .iter()
        .enumerate()
        .map(|(i, n)| col(&format!("{n}_{}", if i < 6 { "residual" } else { "moment" })))
        .collect::<Result<Vec<_>, _>>()?;
    let mut grf = vec![];
    for b in grf_bodies {
        let cs: Vec<Vec<f64>> = ["force_x", "force_y", "force_z", "moment_x", "moment_y", "moment_z"]
            .iter()
            .map(|l| col(&format!("{b}_grf_{l}")))
            .collect::<Result<_, _>>()?;
        grf.push((0..time.len()).map(|k| std::array::from_fn(|c| cs[c][k])).collect());
    }
    let nf = grf_bodies.len();
    Ok(TrackResult {
        formulation: String::new(),
        converged: true,
        status: "from table".into(),
        iterations: 0,
        solve_s: 0.0,
        total_s: 0.0,
        objective: 0.0,
        n_variables: 0,
        q: per("")?,
        qd: per("_u")?,
        qdd: per("_udot")?,
        tau,
        dof_names: dof_names.to_vec(),
        grf_bodies: grf_bodies.to_vec(),
        grf,
        grf_exp: vec![vec![[0.0; 6]; time.len()]; nf],
        time,
        residual_rms_before: [0.0; 6],
        residual_rms_after: [0.0; 6],
        rmse_dof: vec![0.0; dof_names.len()],
        rmse_deg_mean: 0.0,
        rmse_cm_mean: 0.0,
        rmse_marker_cm_mean: 0.0,
        rmse_grf_n_mean: 0.0,
        rmse_grm_nm_mean: 0.0,
    })
}

/// Write `solution.sto` (radians/metres; [`solution_table`]) and `summary.json`.
pub fn write_outputs(r: &TrackResult, dir: &Path) -> Result<serde_json::Value, GaitError> {
    std::fs::create_dir_all(dir).map_err(|e| GaitError::Io(format!("{}: {e}", dir.display())))?;
    let t = solution_table(r)?;
    let st = Storage {
        name: "gaitlab_track_solution".into(),
        header: vec![
            ("version".into(), "1".into()),
            ("".into(), format!("formulation {} status {}", r.formulation, r.status)),
            (
                "".into(),
                "ground reactions: force and moment about the body origin, ground frame".into(),
            ),
        ],
        in_degrees: Some(false),
        table: t,
    };
    write_storage(dir.join("solution.sto"), &st).map_err(|e| GaitError::Io(e.to_string()))?;
    let js = summary_json(r);
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&js).unwrap())
        .map_err(|e| GaitError::Io(e.to_string()))?;
    Ok(js)
}
