//! The `gaitlab` command line.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use crate::engine::store::Store;
use crate::engine::{NodeState, RunOptions};
use crate::registry;
use crate::session::Session;

#[derive(Parser)]
#[command(
    name = "gaitlab",
    version,
    about = "Gait-lab capture sessions to clean data, dynamically consistent motions and reports"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run every stale stage of a session (make-like; cached artifacts are reused).
    Run {
        session: PathBuf,
        /// Worker threads for independent trials (default: all cores).
        #[arg(long, short = 'j', default_value_t = 0)]
        jobs: usize,
        /// Rerun this stage even if fresh (repeatable).
        #[arg(long)]
        force: Vec<String>,
        /// Run only this stage (repeatable); its upstream must be fresh.
        #[arg(long)]
        only: Vec<String>,
        /// Print only errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Show every stage x trial as fresh / stale / missing, and why.
    Status { session: PathBuf },
    /// Print the paths of a stage's current artifacts: `STAGE` or `STAGE/TRIAL`.
    Show { session: PathBuf, node: String },
    /// Build the session's clinical report (through the cached pipeline), copy it to
    /// `reports/<session>.html` beside the session file and print that path.
    Report {
        session: PathBuf,
        /// Open the report in the default browser (xdg-open).
        #[arg(long)]
        open: bool,
        #[arg(long, short = 'j', default_value_t = 0)]
        jobs: usize,
    },
    /// Remove cached objects that no node of the session's current plan references (old
    /// settings, old code, dropped trials).
    Gc {
        session: PathBuf,
        /// List what would be removed, remove nothing.
        #[arg(long)]
        dry_run: bool,
    },
    /// List the stages in dependency order.
    Stages,
    /// C3D utilities.
    C3d {
        #[command(subcommand)]
        cmd: C3dCmd,
    },
    /// Musculoskeletal models: OpenSim `.osim` files or `builtin:fullbody`.
    Model {
        #[command(subcommand)]
        cmd: ModelCmd,
    },
    /// OpenSim Scale Tool drop-in: `gaitlab scale --setup Setup_Scale.xml`.
    Scale {
        #[arg(long)]
        setup: PathBuf,
        /// Average left/right scale factors (the thesis does; OpenSim does not).
        #[arg(long)]
        symmetric: bool,
    },
    /// OpenSim Inverse Kinematics Tool drop-in: `gaitlab ik --setup Setup_IK.xml`.
    Ik {
        #[arg(long)]
        setup: PathBuf,
    },
    /// OpenSim Inverse Dynamics Tool drop-in: `gaitlab id --setup Setup_InverseDynamics.xml`.
    Id {
        #[arg(long)]
        setup: PathBuf,
    },
    /// Dynamically consistent tracking of a motion (like OpenSim's RRA): writes
    /// DIR/solution.sto and DIR/summary.json; exits 1 when the solver did not converge.
    Track {
        #[command(flatten)]
        inputs: TrackInputs,
        /// A1, A2, B1, B2, C1, C2, D1, D2 (METHODS P4.1).
        #[arg(long, default_value = "D2")]
        formulation: String,
    },
    /// Formulation study (METHODS P4.1): run several tracking formulations on one cycle and
    /// write DIR/formulation_study.md|json in the layout of the thesis' Tables 4.2-4.5.
    Study {
        #[command(flatten)]
        inputs: TrackInputs,
        /// `all` or a comma list such as `B2,D2`.
        #[arg(long, default_value = "all")]
        formulations: String,
        /// Wall-time cap per solve (s); a capped solve is reported as not converged.
        #[arg(long, default_value_t = 120.0)]
        max_wall_s: f64,
    },
    /// Inspect a folder of capture files (C3D, TRC + GRF MOT, crutch load-cell CSV) and write a
    /// commented session file of what it guesses (never overwrites one).
    Init {
        dir: PathBuf,
        /// Session file to write (default: DIR/session.toml).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write a synthetic capture session with its ground truth to DIR.
    Demo {
        dir: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// `model` (the thesis session from the built-in full-body model: static, crutch
        /// calibration, PASS/ACT40/ACT60 crutch-orthosis walks, normal walk; balanced,
        /// dynamically consistent loads; runs every stage) or `kinematic` (the small
        /// parametric marker walker).
        #[arg(long, default_value = "model")]
        generator: String,
    },
}

/// Inputs shared by `track` and `study`.
#[derive(clap::Args)]
struct TrackInputs {
    #[arg(long)]
    model: String,
    /// Coordinates (.mot/.sto), e.g. IK output.
    #[arg(long)]
    coordinates: PathBuf,
    /// OpenSim ExternalLoads .xml (its datafile is the GRF .mot).
    #[arg(long)]
    loads: PathBuf,
    /// GRF .mot overriding the XML's datafile.
    #[arg(long)]
    grf: Option<PathBuf>,
    #[arg(long)]
    start: f64,
    #[arg(long)]
    end: f64,
    /// Mesh intervals.
    #[arg(long)]
    nodes: Option<usize>,
    /// full (±5 % of the experimental residual RMS) or half (±50 %).
    #[arg(long, default_value = "full")]
    residual_reduction: String,
    /// Threads evaluating the collocation points (results are bit-identical for any count).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    #[arg(long)]
    out: PathBuf,
}

impl TrackInputs {
    fn into_args(self, formulation: String) -> gaitlab_gait::TrackArgs {
        gaitlab_gait::TrackArgs {
            model: self.model,
            coordinates: self.coordinates,
            loads: self.loads,
            grf: self.grf,
            start: self.start,
            end: self.end,
            formulation,
            nodes: self.nodes,
            residual_reduction: self.residual_reduction,
            threads: self.threads,
            out: self.out,
        }
    }
}

#[derive(Subcommand)]
enum ModelCmd {
    /// Bodies, joints, coordinates with ranges, markers, total mass, DOF count.
    Info {
        model: String,
        /// full | hat | crutches:forearm | crutches:hand | orthoses, combined with '+'
        #[arg(long)]
        variant: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Model marker positions (lab frame) for every row of an OpenSim motion (.mot/.sto).
    Markers {
        model: String,
        #[arg(long)]
        variant: Option<String>,
        #[arg(long)]
        motion: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum C3dCmd {
    /// Header, rates, counts, labels, units, plate types and events.
    Info {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Write markers.trc, grf.mot and Parquet/JSON tables of a C3D file.
    Export {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn main() -> i32 {
    let cli = Cli::parse();
    match dispatch(cli.cmd) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            1
        }
    }
}

fn load(session: &Path) -> Result<(Session, Store), String> {
    let s = Session::load(session)?;
    let store = Store::new(s.cache_dir());
    Ok((s, store))
}

fn dispatch(cmd: Cmd) -> Result<i32, String> {
    match cmd {
        Cmd::Run {
            session,
            jobs,
            force,
            only,
            quiet,
        } => {
            let (s, store) = load(&session)?;
            let engine = registry::engine();
            let opts = RunOptions {
                jobs,
                force,
                only,
                bars: std::io::stderr().is_terminal(),
                quiet,
            };
            let t0 = std::time::Instant::now();
            let sum = engine.run(&s, &store, &s.dir, &opts)?;
            if !quiet {
                eprintln!(
                    "{} ran, {} fresh, {} failed, {} skipped in {:.2} s",
                    sum.ran.len(),
                    sum.fresh.len(),
                    sum.failed.len(),
                    sum.skipped.len(),
                    t0.elapsed().as_secs_f64()
                );
            }
            for (n, e) in &sum.failed {
                eprintln!("error: {n}: {e}");
            }
            Ok(if sum.failed.is_empty() { 0 } else { 1 })
        }
        Cmd::Gc { session, dry_run } => {
            let (s, store) = load(&session)?;
            let (removed, bytes) = registry::engine().gc(&s, &store, &s.dir, dry_run)?;
            for d in &removed {
                println!("{}", d.display());
            }
            eprintln!(
                "{} {} object(s), {:.1} MB",
                if dry_run { "would remove" } else { "removed" },
                removed.len(),
                bytes as f64 / 1e6
            );
            Ok(0)
        }
        Cmd::Status { session } => {
            let (s, store) = load(&session)?;
            let engine = registry::engine();
            let st = engine.status(&s, &store, &s.dir)?;
            let w = st.iter().map(|n| n.node.to_string().len()).max().unwrap_or(10);
            for n in st {
                let (word, why) = match &n.state {
                    NodeState::Fresh => ("fresh", String::new()),
                    NodeState::Missing => ("missing", "never run".to_string()),
                    NodeState::Stale(r) => ("stale", r.join("; ")),
                    NodeState::Waiting(r) => ("stale", r.clone()),
                };
                println!("{:w$}  {:7}  {}", n.node.to_string(), word, why, w = w);
            }
            Ok(0)
        }
        Cmd::Show { session, node } => {
            let (s, store) = load(&session)?;
            let engine = registry::engine();
            let (stage, unit) = match node.split_once('/') {
                Some((a, b)) => (a.to_string(), Some(b.to_string())),
                None => (node.clone(), None),
            };
            if !engine.has_stage(&stage) {
                return Err(format!("unknown stage '{stage}'"));
            }
            let st = engine.status(&s, &store, &s.dir)?;
            let mut any = false;
            for n in st
                .iter()
                .filter(|n| n.node.stage == stage && unit.as_ref().is_none_or(|u| *u == n.node.unit))
            {
                any = true;
                match (&n.state, &n.dir, &n.manifest) {
                    (NodeState::Fresh, Some(dir), Some(m)) => {
                        for o in &m.outputs {
                            println!("{}", dir.join(&o.file).display());
                        }
                    }
                    _ => {
                        return Err(format!(
                            "{} is not up to date: run `gaitlab run {}` first",
                            n.node,
                            session.display()
                        ))
                    }
                }
            }
            if !any {
                return Err(format!("no node {node} in this session"));
            }
            Ok(0)
        }
        Cmd::Report { session, open, jobs } => {
            let (s, store) = load(&session)?;
            let engine = registry::engine();
            let opts = RunOptions {
                jobs,
                bars: std::io::stderr().is_terminal(),
                quiet: true,
                ..Default::default()
            };
            let sum = engine.run(&s, &store, &s.dir, &opts)?;
            for (n, e) in &sum.failed {
                eprintln!("error: {n}: {e}");
            }
            let st = engine.status(&s, &store, &s.dir)?;
            let node = st
                .iter()
                .find(|n| n.node.stage == "report")
                .ok_or("the session has no walking trial to report on")?;
            let (Some(dir), NodeState::Fresh) = (&node.dir, &node.state) else {
                return Err("the report could not be built (see the errors above)".into());
            };
            let html = publish_report(&s, &dir.join("report.html"))?;
            println!("{}", html.display());
            if open {
                if let Err(e) = std::process::Command::new("xdg-open").arg(&html).spawn() {
                    eprintln!("note: could not open a browser ({e}); open the file above");
                }
            }
            Ok(if sum.failed.is_empty() { 0 } else { 1 })
        }
        Cmd::Stages => {
            for s in registry::engine().stages() {
                println!("{:20} v{}  {}", s.name(), s.version(), s.about());
            }
            Ok(0)
        }
        Cmd::Model { cmd } => match cmd {
            ModelCmd::Info { model, variant, json } => {
                crate::adapters::model_cmd::info(&model, variant.as_deref(), json)
            }
            ModelCmd::Markers {
                model,
                variant,
                motion,
                out,
            } => crate::adapters::model_cmd::markers(&model, variant.as_deref(), &motion, &out),
        },
        Cmd::Scale { setup, symmetric } => crate::adapters::opensim_cmd::scale(&setup, symmetric),
        Cmd::Ik { setup } => crate::adapters::opensim_cmd::ik(&setup),
        Cmd::Id { setup } => crate::adapters::opensim_cmd::id(&setup),
        Cmd::Track { inputs, formulation } => {
            let args = inputs.into_args(formulation);
            let out = args.out.clone();
            let s = gaitlab_gait::run_track_command(&args).map_err(|e| e.to_string())?;
            println!("{}", out.join("summary.json").display());
            let status = s.json["status"].as_str().unwrap_or("failed").to_string();
            eprintln!(
                "track {}: {} in {} iterations, {:.1} s",
                args.formulation,
                status,
                s.json["iterations"],
                s.json["solve_s"].as_f64().unwrap_or(f64::NAN)
            );
            Ok(if status == "converged" { 0 } else { 1 })
        }
        Cmd::Study {
            inputs,
            formulations,
            max_wall_s,
        } => {
            let args = inputs.into_args(formulations);
            let out = args.out.clone();
            let study = gaitlab_gait::run_formulation_study_command(&args, max_wall_s).map_err(|e| e.to_string())?;
            print!("{}", study.markdown());
            println!("{}", out.join("formulation_study.md").display());
            Ok(0)
        }
        Cmd::C3d { cmd } => crate::adapters::c3d_cmd::run(cmd_to(cmd)),
        Cmd::Init { dir, out } => {
            println!("{}", crate::adapters::init_cmd::run(&dir, out.as_deref())?);
            Ok(0)
        }
        Cmd::Demo { dir, seed, generator } => {
            use crate::adapters::demo::Generator;
            let g = match generator.as_str() {
                "kinematic" => Generator::Kinematic,
                "model" => Generator::Model,
                other => return Err(format!("--generator {other}: expected kinematic or model")),
            };
            let summary = crate::adapters::demo::write(&dir, seed, g)?;
            println!("{summary}");
            Ok(0)
        }
    }
}

fn cmd_to(c: C3dCmd) -> crate::adapters::c3d_cmd::C3dCommand {
    use crate::adapters::c3d_cmd::C3dCommand;
    match c {
        C3dCmd::Info { file, json } => C3dCommand::Info { file, json },
        C3dCmd::Export { file, out } => C3dCommand::Export { file, out },
    }
}

/// The report at a stable place beside the session: `reports/<session name or file stem>.html`
/// (and its `_parameters.csv`, `_changes.csv`), each replaced atomically (written beside it, then renamed), so a reader never sees half a file.
fn publish_report(s: &Session, cached: &std::path::Path) -> Result<PathBuf, String> {
    let stem = if s.file.session.name.trim().is_empty() {
        s.path
            .file_stem()
            .map(|x| x.to_string_lossy().to_string())
            .unwrap_or_else(|| "session".into())
    } else {
        s.file.session.name.trim().to_string()
    };
    let safe: String = stem
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let dir = s.dir.join("reports");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let copy = |from: &std::path::Path, name: String| -> Result<PathBuf, String> {
        let out = dir.join(&name);
        let tmp = dir.join(format!(".{name}.{}", std::process::id()));
        std::fs::copy(from, &tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &out).map_err(|e| format!("{}: {e}", out.display()))?;
        Ok(out)
    };
    // the tables first: the page a reader opens is the last to change
    for t in ["parameters", "changes"] {
        copy(&cached.with_file_name(format!("{t}.csv")), format!("{safe}_{t}.csv"))?;
    }
    copy(cached, format!("{safe}.html"))
}
