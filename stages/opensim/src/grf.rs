//! Plate wrenches as an OpenSim ground-reaction storage (`grf.mot`): per plate i (from 1)
//! `ground_force_<i>_vx|vy|vz` (N), `ground_force_<i>_px|py|pz` (centre of pressure, m) and
//! `ground_torque_<i>_x|y|z` (free moment about the CoP, N·m, along the plate normal), lab
//! frame, as OpenSim's ExternalLoads expects with `point_expressed_in_body = ground`. Where the
//! CoP is undefined (plate unloaded) force, point and torque are written as 0, as OpenSim
//! tools do.

use gaitlab_mocap::sync::plate_frame;
use gaitlab_mocap::{ForcePlate, PlateData};
use gaitlab_table::Table;

use crate::storage::Storage;

pub fn plates_to_storage(pd: &PlateData, geometry: &[ForcePlate]) -> Storage {
    let n = pd.n_samples();
    let mut t = Table::new();
    t.push(
        "time_s",
        (0..n).map(|i| pd.start_time_s + i as f64 / pd.rate_hz).collect(),
    )
    .expect("fresh");
    for (pi, p) in pd.plates.iter().enumerate() {
        let nrm = geometry.get(pi).map(|g| plate_frame(g).0).unwrap_or([0.0, 0.0, 1.0]);
        let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(n); 9];
        for i in 0..n {
            let ok = p.cop_m[i].iter().all(|v| v.is_finite());
            for k in 0..3 {
                cols[k].push(if ok { p.force_n[i][k] } else { 0.0 });
                cols[3 + k].push(if ok { p.cop_m[i][k] } else { 0.0 });
                cols[6 + k].push(if ok && p.tz_nm[i].is_finite() {
                    p.tz_nm[i] * nrm[k]
                } else {
                    0.0
                });
            }
        }
        let i = pi + 1;
        let names = [
            format!("ground_force_{i}_vx"),
            format!("ground_force_{i}_vy"),
            format!("ground_force_{i}_vz"),
            format!("ground_force_{i}_px"),
            format!("ground_force_{i}_py"),
            format!("ground_force_{i}_pz"),
            format!("ground_torque_{i}_x"),
            format!("ground_torque_{i}_y"),
            format!("ground_torque_{i}_z"),
        ];
        for (name, c) in names.into_iter().zip(cols) {
            t.push(name, c).expect("same length");
        }
    }
    Storage::new("grf", None, t)
}
