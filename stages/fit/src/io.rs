//! File glue: OpenSim `.mot`/`.sto` in and out (through `gaitlab-opensim`) as this crate's
//! series, IK/ID outputs in the layout OpenSim's tools write.

use crate::error::{FitError, Result};
use crate::filter::Series;
use crate::id::IdResult;
use crate::ik::IkResult;
use crate::modelinfo::{motion_types, OsimMotion};
use gaitlab_body::Model;
use gaitlab_opensim::storage::{read_storage, write_storage, Storage};
use gaitlab_table::Table;
use std::path::Path;

/// Read a storage file: the series (time + columns) and whether it is in degrees (see
/// `Storage::in_degrees_or_legacy`).
pub fn read_series(path: &Path) -> Result<(Series, bool)> {
    let st = read_storage(path).map_err(|e| FitError::io(path, e))?;
    let t = &st.table;
    let time = t
        .get("time_s")
        .ok_or_else(|| FitError::data(path, "time", "no time column"))?
        .to_vec();
    let mut names = vec![];
    let mut cols = vec![];
    for (n, c) in t.columns() {
        if n == "time_s" {
            continue;
        }
        names.push(n.to_string());
        cols.push(c.to_vec());
    }
    Ok((Series { time, names, cols }, st.in_degrees_or_legacy(path)))
}

/// Write columns as an OpenSim storage file with the classic header.
pub fn write_series(
    path: &Path,
    name: &str,
    in_degrees: Option<bool>,
    extra_header: &[&str],
    s: &Series,
) -> Result<()> {
    let mut t = Table::new();
    t.push("time_s", s.time.clone()).map_err(|e| FitError::io(path, e))?;
    for (n, c) in s.names.iter().zip(&s.cols) {
        t.push(n.clone(), c.clone()).map_err(|e| FitError::io(path, e))?;
    }
    let mut st = Storage::new(name, in_degrees, t);
    st.header.push(("nRows".into(), String::new()));
    st.header.push(("nColumns".into(), String::new()));
    st.header.push(("inDegrees".into(), String::new()));
    for h in extra_header {
        st.header.push((String::new(), h.to_string()));
    }
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| FitError::io(dir, e))?;
        }
    }
    write_storage(path, &st).map_err(|e| FitError::io(path, e))
}

/// IK coordinates as OpenSim writes them (`Coordinates`, all model coordinates, rotational
/// ones in degrees when `degrees`).
pub fn ik_series(model: &Model, res: &IkResult, degrees: bool) -> Series {
    let mt = motion_types(model);
    let nc = res.coordinate_names.len();
    let mut cols = vec![Vec::with_capacity(res.times.len()); nc];
    for row in &res.coordinates {
        for c in 0..nc {
            let v = row[c];
            cols[c].push(if degrees && mt[c] == OsimMotion::Rotational {
                v.to_degrees()
            } else {
                v
            });
        }
    }
    Series {
        time: res.times.clone(),
        names: res.coordinate_names.clone(),
        cols,
    }
}

/// Write the IK motion (`.mot`, degrees like OpenSim's IK tool).
pub fn write_ik_motion(path: &Path, model: &Model, res: &IkResult) -> Result<()> {
    let s = ik_series(model, res, true);
    write_series(
        path,
        "Coordinates",
        Some(true),
        &["", "Units are S.I. units (second, meters, Newtons, ...)", "If the header above contains a line with 'inDegrees', this indicates whether rotational values are in degrees (yes) or radians (no).", ""],
        &s,
    )
}

/// Marker errors per frame (`total_squared_error`, `marker_error_RMS`, `marker_error_max`,
/// like OpenSim's `_ik_marker_errors.sto`) plus one column per marker (m).
pub fn write_ik_marker_errors(path: &Path, res: &IkResult) -> Result<()> {
    let mut names = vec![
        "total_squared_error".to_string(),
        "marker_error_RMS".into(),
        "marker_error_max".into(),
    ];
    let mut cols = vec![
        res.frames.iter().map(|f| f.total_squared).collect::<Vec<_>>(),
        res.frames.iter().map(|f| f.rms).collect(),
        res.frames.iter().map(|f| f.max).collect(),
    ];
    for (k, m) in res.marker_names.iter().enumerate() {
        names.push(format!("{m}_error"));
        cols.push(res.frames.iter().map(|f| f.marker_error[k]).collect());
    }
    write_series(
        path,
        "Model Marker Errors from IK",
        Some(false),
        &[],
        &Series {
            time: res.times.clone(),
            names,
            cols,
        },
    )
}

/// Write generalised forces like OpenSim's ID tool (`Inverse Dynamics Generalized Forces`).
pub fn write_id(path: &Path, res: &IdResult) -> Result<()> {
    let nc = res.labels.len();
    let mut cols = vec![Vec::with_capacity(res.times.len()); nc];
    for row in &res.forces {
        for k in 0..nc {
            cols[k].push(row[k]);
        }
    }
    write_series(
        path,
        "Inverse Dynamics Generalized Forces",
        Some(false),
        &[],
        &Series {
            time: res.times.clone(),
            names: res.labels.clone(),
            cols,
        },
    )
}
