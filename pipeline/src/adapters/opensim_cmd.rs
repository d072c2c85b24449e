//! OpenSim drop-in commands: `gaitlab scale|ik|id --setup FILE.xml` read OpenSim setup files
//! (paths relative to the setup file's folder, as OpenSim does) and write OpenSim outputs.

use std::path::Path;

use gaitlab_fit as fit;

pub fn scale(setup: &Path, symmetric: bool) -> Result<i32, String> {
    let s = fit::run_scale_setup_with(setup, symmetric).map_err(|e| e.to_string())?;
    eprintln!("scaled in {:.2} s", s.wall_s);
    for o in &s.outputs {
        println!("{}", o.display());
    }
    Ok(0)
}

pub fn ik(setup: &Path) -> Result<i32, String> {
    let s = fit::run_ik_setup(setup).map_err(|e| e.to_string())?;
    eprintln!(
        "IK: marker RMS {:.2} mm, max {:.2} mm in {:.2} s",
        s.marker_rms * 1000.0,
        s.marker_max * 1000.0,
        s.wall_s
    );
    for (name, mean, max) in s.worst_markers.iter().take(3) {
        eprintln!(
            "  worst marker {name}: mean {:.2} mm, max {:.2} mm",
            mean * 1000.0,
            max * 1000.0
        );
    }
    println!("{}", s.motion_file.display());
    if let Some(e) = &s.errors_file {
        println!("{}", e.display());
    }
    Ok(0)
}

pub fn id(setup: &Path) -> Result<i32, String> {
    let s = fit::run_id_setup(setup).map_err(|e| e.to_string())?;
    let res: Vec<String> = s.residual_rms.iter().map(|(n, v)| format!("{n} {v:.2}")).collect();
    eprintln!("ID in {:.2} s; residual RMS: {}", s.wall_s, res.join(", "));
    println!("{}", s.output_file.display());
    Ok(0)
}
