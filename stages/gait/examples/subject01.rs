//! One subject01 (Gait2354) DC tracking solve.
//! `cargo run --release -p gaitlab-gait --example subject01 -- [FORMULATION] [INTERVALS] [T0] [T1] [full|half] [OUTDIR]`
use gaitlab_gait::*;
use std::path::PathBuf;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let args = TrackArgs {
        model: data
            .join("opensim-reference/gait2354_subject01/subject01_simbody.osim")
            .display()
            .to_string(),
        coordinates: std::env::var("COORDS")
            .map(PathBuf::from)
            .unwrap_or_else(|_| data.join("opensim-reference/gait2354_subject01/subject01_walk1_ik.mot")),
        loads: data.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1_grf.xml"),
        grf: None,
        formulation: a.get(1).cloned().unwrap_or("D2".into()),
        nodes: Some(a.get(2).map(|s| s.parse().unwrap()).unwrap_or(50)),
        start: a.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.6183),
        end: a.get(4).map(|s| s.parse().unwrap()).unwrap_or(1.6),
        residual_reduction: a.get(5).cloned().unwrap_or("full".into()),
        threads: std::env::var("THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(1),
        out: PathBuf::from(a.get(6).cloned().unwrap_or("/tmp/gait_track".into())),
    };
    if ["GN", "PRINT", "WARM", "HS", "SIGACC", "LBFGS", "CURVATURE"]
        .iter()
        .any(|v| std::env::var(v).is_ok())
    {
        // Variant: residual curvature dropped from the Hessian.
        let (model, _) = gaitlab_opensim::load_model(&args.model).unwrap();
        let r = load_opensim_reference(
            &model,
            &args.coordinates,
            Some(&args.loads),
            None,
            args.start,
            args.end,
            &LoadOptions::default(),
        )
        .unwrap();
        let cfg = TrackConfig {
            formulation: Formulation::parse(&args.formulation).unwrap(),
            intervals: args.nodes.unwrap(),
            residual_curvature: ResidualCurvature::parse(&std::env::var("CURVATURE").unwrap_or("auto".into())).unwrap(),
            reduction: Reduction::parse(&args.residual_reduction).unwrap(),
            print_level: std::env::var("PRINT").ok().and_then(|v| v.parse().ok()).unwrap_or(0),
            max_wall_time_s: std::env::var("WALL").ok().and_then(|v| v.parse().ok()).unwrap_or(0.0),
            marker_hessian_exact: std::env::var("GN_MARKERS").is_err(),
            transcription: parse_transcription(if std::env::var("HS").is_ok() {
                "hs"
            } else {
                "trapezoidal"
            })
            .unwrap(),
            sigma_acc: std::env::var("SIGACC")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(100.0),
            hessian: if std::env::var("LBFGS").is_ok() {
                gaitlab_ocp::HessianMode::LimitedMemory
            } else {
                gaitlab_ocp::HessianMode::Exact
            },
            ..Default::default()
        };
        let mut cfg = cfg;
        if let Ok(wf) = std::env::var("WARM") {
            // Continuation: solve WARM (e.g. D2) first and start from its solution.
            let w = track(
                &model,
                &r,
                &TrackConfig {
                    formulation: Formulation::parse(&wf).unwrap(),
                    print_level: 0,
                    reduction: std::env::var("WARM_RED")
                        .ok()
                        .map(|v| Reduction::parse(&v).unwrap())
                        .unwrap_or(cfg.reduction),
                    ..cfg.clone()
                },
            )
            .unwrap();
            eprintln!(
                "warm start {}: {} {} it {:.2} s",
                w.formulation, w.status, w.iterations, w.solve_s
            );
            cfg.warm_start = Some(std::sync::Arc::new(w));
        }
        let res = track(&model, &r, &cfg).unwrap();
        println!(
            "{}",
            serde_json::to_string_pretty(&write_outputs(&res, &args.out).unwrap()).unwrap()
        );
        return;
    }
    match run_track_command(&args) {
        Ok(s) => println!("{}", serde_json::to_string_pretty(&s.json).unwrap()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1)
        }
    }
}
