//! `gaitlab c3d info|export`.

use std::path::PathBuf;

use gaitlab_mocap as mocap;

use crate::engine::parquet_io;
use crate::engine::store::write_atomic;

pub enum C3dCommand {
    Info { file: PathBuf, json: bool },
    Export { file: PathBuf, out: PathBuf },
}

pub fn run(cmd: C3dCommand) -> Result<i32, String> {
    match cmd {
        C3dCommand::Info { file, json } => {
            let c = mocap::c3d::C3dFile::open(&file).map_err(|e| e.to_string())?;
            let info = c.info_json();
            if json {
                println!("{}", serde_json::to_string_pretty(&info).expect("json"));
            } else {
                print_info(&info);
            }
            Ok(0)
        }
        C3dCommand::Export { file, out } => {
            let cap = mocap::c3d::read(&file).map_err(|e| e.to_string())?;
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let tmp = |name: &str| out.join(format!(".tmp-{name}-{}", std::process::id()));
            let commit = |name: &str| -> Result<(), String> {
                std::fs::rename(tmp(name), out.join(name)).map_err(|e| format!("{}: {e}", out.join(name).display()))
            };
            gaitlab_opensim::trc::write_trc(tmp("markers.trc"), &cap.markers, gaitlab_opensim::trc::LengthUnit::Mm)
                .map_err(|e| e.to_string())?;
            commit("markers.trc")?;
            let grf = gaitlab_opensim::grf::plates_to_storage(&cap.plate_data, &cap.plates);
            gaitlab_opensim::storage::write_storage(tmp("grf.mot"), &grf).map_err(|e| e.to_string())?;
            commit("grf.mot")?;
            for (name, t) in [
                ("markers.parquet", cap.markers.to_table()),
                ("analog.parquet", cap.analogs.to_table()),
                ("forceplates.parquet", cap.plate_data.to_table()),
            ] {
                parquet_io::write(&tmp(name), &t, &[("source".into(), file.display().to_string())])
                    .map_err(|e| e.to_string())?;
                commit(name)?;
            }
            let ev = serde_json::to_vec_pretty(&cap.events).expect("json");
            write_atomic(&out.join("events.json"), &ev)?;
            println!("{}", out.display());
            Ok(0)
        }
    }
}

fn print_info(v: &serde_json::Value) {
    fn walk(prefix: &str, v: &serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&p, x);
                }
            }
            serde_json::Value::Array(a) if a.iter().all(|x| !x.is_object()) => {
                let items: Vec<String> = a
                    .iter()
                    .map(|x| x.as_str().map(String::from).unwrap_or_else(|| x.to_string()))
                    .collect();
                println!("{prefix}: {}", items.join(", "));
            }
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    walk(&format!("{prefix}[{i}]"), x);
                }
            }
            serde_json::Value::String(s) => println!("{prefix}: {s}"),
            x => println!("{prefix}: {x}"),
        }
    }
    walk("", v);
}
