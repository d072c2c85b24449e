//! The fuzz targets: every reader a user's file reaches, on bytes (no file is opened). A
//! reader may refuse an input, but its error must be one line naming the file; a panic, a
//! multi-line error or an error without the file's name fails the input.

use gaitlab_mocap::c3d::C3dFile;
use gaitlab_mocap::loadcell::{parse_loadcell_csv, LoadCellOptions};
use gaitlab_opensim::setup::{external_loads_from_str, marker_set_from_str, scale_set_from_str, ToolSetup};
use gaitlab_opensim::{osim, storage, trc};
use gaitlab_pipeline::session::Session;
use std::fmt::Display;
use std::path::Path;

pub const TARGETS: [&str; 7] = ["c3d", "trc", "storage", "osim", "setup", "session", "loadcell"];

/// Run `target` on `data`; `false` when the target is unknown.
pub fn run(target: &str, data: &[u8]) -> bool {
    match target {
        "c3d" => c3d(data),
        "trc" => text_reader(data, "input.trc", |p, b| {
            trc::parse_trc_file(p, b).map(|t| t.to_table())
        }),
        "storage" => text_reader(data, "input.sto", storage::parse_storage),
        "osim" => osim_model(data),
        "setup" => setup(data),
        "session" => session(data),
        "loadcell" => loadcell(data),
        _ => return false,
    }
    true
}

/// A refusal must be one line and name `file` (`None`: the reader has no file name to give).
fn check_err(e: impl Display, file: Option<&str>) {
    let m = e.to_string();
    assert!(!m.contains('\n'), "error of more than one line: {m:?}");
    if let Some(f) = file {
        assert!(m.contains(f), "error does not name the file {f}: {m:?}");
    }
}

fn check<T, E: Display>(r: Result<T, E>, file: Option<&str>) -> Option<T> {
    r.map_err(|e| check_err(e, file)).ok()
}

fn c3d(data: &[u8]) {
    let Some(f) = check(C3dFile::from_bytes(data, "input.c3d"), Some("input.c3d")) else {
        return;
    };
    // what `gaitlab c3d` and the ingest stage do with a file that reads
    let _ = f.to_capture();
    let _ = f.info_json();
    let _ = f.parameters_json();
    for e in f.force_plates().1 {
        check_err(e, Some("input.c3d"));
    }
}

fn text_reader<T, E: Display>(data: &[u8], name: &str, read: impl Fn(&Path, &[u8]) -> Result<T, E>) {
    check(read(Path::new(name), data), Some(name));
}

fn osim_model(data: &[u8]) {
    let xml = String::from_utf8_lossy(data);
    if let Some((def, _)) = check(osim::read::parse_osim(&xml), None) {
        check(gaitlab_body::Model::new(def), None);
    }
}

/// Every setup reader on the same XML: tool setups (scale, IK, ID), marker set, scale set,
/// ExternalLoads.
fn setup(data: &[u8]) {
    let txt = String::from_utf8_lossy(data);
    let f = Path::new("/nonexistent-fuzz-dir/input.xml");
    let name = Some("input.xml");
    check(marker_set_from_str(f, &txt), name);
    check(scale_set_from_str(f, &txt), name);
    check(external_loads_from_str(f, &txt), name);
    let Some(t) = check(ToolSetup::parse(f, &txt), name) else {
        return;
    };
    check(t.model_file(), name);
    check(t.time_range(), name);
    check(t.ik_task_set(), name);
    check(t.accuracy(), name);
    check(t.external_loads_file(), name);
    check(t.lowpass_cutoff_hz(), name);
    check(t.mass(), name);
    check(t.scale_parts(), name);
    check(t.scaler_marker_file(), name);
    let _ = (t.output_motion_file(), t.output_gen_force_file(), t.coordinate_file());
}

fn session(data: &[u8]) {
    let txt = String::from_utf8_lossy(data);
    check(
        Session::parse(Path::new("/nonexistent-fuzz-dir/input.toml"), &txt),
        Some("input.toml"),
    );
}

fn loadcell(data: &[u8]) {
    let opts = LoadCellOptions::default();
    check(
        parse_loadcell_csv(Path::new("input.csv"), data, &opts),
        Some("input.csv"),
    );
    let foreign = LoadCellOptions {
        time_column: Some("AlignedTime(s)".into()),
        ignore_columns: vec!["Command".into()],
        ..LoadCellOptions::default()
    };
    check(
        parse_loadcell_csv(Path::new("input.csv"), data, &foreign),
        Some("input.csv"),
    );
}
