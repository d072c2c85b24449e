//! `gaitlab model info|markers`.

use std::path::Path;

use gaitlab_body as body;
use gaitlab_mocap::MarkerData;

/// `spec` is a `.osim` path or `builtin:fullbody`; `variant` e.g. `hat`, `full+crutches:hand`.
pub fn load(spec: &str, variant: Option<&str>) -> Result<body::Model, String> {
    let full = match variant {
        Some(v) => format!("{spec}?variant={v}"),
        None => spec.to_string(),
    };
    if !spec.starts_with("builtin:") && !Path::new(spec).is_file() {
        return Err(format!("{spec}: model file not found"));
    }
    let (m, warnings) = gaitlab_opensim::load_model(&full).map_err(|e| format!("{spec}: {e}"))?;
    for w in warnings {
        eprintln!("warning: {spec}: {w}");
    }
    Ok(m)
}

pub fn info(spec: &str, variant: Option<&str>, json: bool) -> Result<i32, String> {
    let m = load(spec, variant)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&m.info_json()).expect("json"));
    } else {
        print!("{}", m.info_text());
    }
    Ok(0)
}

/// Model marker positions (lab frame) for every row of an OpenSim motion, written as a TRC at
/// the motion's rate, as OpenSim's IK writes its model marker locations.
pub fn markers(spec: &str, variant: Option<&str>, motion: &Path, out: &Path) -> Result<i32, String> {
    let m = load(spec, variant)?;
    let st = gaitlab_opensim::storage::read_storage(motion).map_err(|e| e.to_string())?;
    let in_degrees = st.in_degrees.unwrap_or(true);
    let names: Vec<String> = st.table.names().to_vec();
    let n = st.table.n_rows();
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|r| st.table.columns().map(|(_, c)| c[r]).collect())
        .collect();
    let mr = body::model_markers_for_motion(&m, &names, in_degrees, &rows)
        .map_err(|e| format!("{}: {e}", motion.display()))?;
    if !mr.missing_coordinates.is_empty() {
        eprintln!(
            "warning: {}: no column for {} (held at their defaults)",
            motion.display(),
            mr.missing_coordinates.join(", ")
        );
    }
    let time = st
        .table
        .get("time_s")
        .ok_or_else(|| format!("{}: no time column", motion.display()))?;
    let rate = if n > 1 {
        (n - 1) as f64 / (time[n - 1] - time[0])
    } else {
        1.0
    };
    let nm = mr.marker_names.len();
    let mut xyz = Vec::with_capacity(n * nm);
    for r in &mr.rows {
        for k in 0..nm {
            xyz.push([r[3 * k], r[3 * k + 1], r[3 * k + 2]]);
        }
    }
    let md = MarkerData {
        rate_hz: rate,
        start_time_s: time.first().copied().unwrap_or(0.0),
        labels: mr.marker_names.clone(),
        n_frames: n,
        xyz_m: xyz,
    };
    // keep the motion's own time column (OpenSim files often carry rounded times)
    let trc = gaitlab_opensim::trc::TrcFile {
        name: out
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default(),
        data_rate_hz: rate,
        camera_rate_hz: rate,
        units: gaitlab_opensim::trc::LengthUnit::Mm,
        orig_data_rate_hz: rate,
        orig_data_start_frame: 1,
        orig_num_frames: n,
        frame_numbers: (1..=n as i64).collect(),
        times_s: time.to_vec(),
        markers: md,
    };
    let tmp = out.with_extension(format!("tmp-{}", std::process::id()));
    gaitlab_opensim::trc::write_trc_file(&tmp, &trc).map_err(|e| e.to_string())?;
    std::fs::rename(&tmp, out).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("{}", out.display());
    Ok(0)
}
