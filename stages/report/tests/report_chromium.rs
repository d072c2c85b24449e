//! Render a report of a generated session and open it in headless Chromium: the dumped DOM must
//! hold the figures and tables, the page must log no error, and a screenshot of the first page
//! (1240 × 1754 px, A4 at 150 dpi) is written to `$CARGO_TARGET_TMPDIR/report_page1.png`.
//!
//! A missing browser fails the test: install Debian's `chromium` (or set `GAITLAB_CHROMIUM`).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use gaitlab_report::*;
use gaitlab_synth::demo_session;
use gaitlab_table::Table;

/// Plausible clinical joint-angle curves (deg) as a function of the side's cycle phase u, with
/// condition-specific gains; a stand-in for IK output.
fn angle_curves(t: &[f64], cycle: f64, gain: f64, seed: f64) -> Table {
    let mut a = Table::new();
    a.push("time_s", t.to_vec()).unwrap();
    let ph = |t: f64, off: f64| (t / cycle - off).rem_euclid(1.0);
    let g = |u: f64, c: f64, w: f64| (-((u - c) / w).powi(2)).exp();
    let rad = |v: f64| v.to_radians();
    let whole = |f: &dyn Fn(f64) -> f64| t.iter().map(|&x| rad(f(2.0 * PI * x / cycle))).collect::<Vec<f64>>();
    a.push("pelvis_tilt", whole(&|w| 10.0 + 2.0 * (2.0 * w).cos() + seed))
        .unwrap();
    a.push("pelvis_list", whole(&|w| 4.0 * gain * w.sin())).unwrap();
    a.push("pelvis_rotation", whole(&|w| 5.0 * (w + 0.5).sin())).unwrap();
    a.push("lumbar_extension", whole(&|w| -5.0 + 1.5 * (2.0 * w).cos()))
        .unwrap();
    a.push("lumbar_bending", whole(&|w| 3.0 * gain * gain * w.sin()))
        .unwrap();
    for (s, off) in [("r", 0.0), ("l", 0.5)] {
        let side = |f: &dyn Fn(f64) -> f64| t.iter().map(|&x| rad(f(ph(x, off)))).collect::<Vec<f64>>();
        a.push(
            format!("hip_flexion_{s}"),
            side(&|u| 10.0 + 22.0 * gain * (2.0 * PI * u).cos() - 4.0 * (4.0 * PI * u).sin()),
        )
        .unwrap();
        a.push(
            format!("hip_adduction_{s}"),
            side(&|u| 5.0 * gain * (2.0 * PI * u).sin() - 1.0),
        )
        .unwrap();
        a.push(format!("hip_rotation_{s}"), side(&|u| 3.0 * (2.0 * PI * u + 1.0).sin()))
            .unwrap();
        a.push(
            format!("knee_angle_{s}"),
            side(&|u| 5.0 + 12.0 * g(u, 0.15, 0.07) + 55.0 * gain * g(u, 0.72, 0.12) + 5.0 * g(u, 1.0, 0.06)),
        )
        .unwrap();
        a.push(
            format!("ankle_angle_{s}"),
            side(&|u| 4.0 * (2.0 * PI * u).sin() - 16.0 * g(u, 0.63, 0.06) + 6.0 * g(u, 0.85, 0.1)),
        )
        .unwrap();
        a.push(
            format!("arm_flex_{s}"),
            side(&|u| 15.0 * gain * gain * (2.0 * PI * u + PI).cos()),
        )
        .unwrap();
        a.push(
            format!("elbow_flex_{s}"),
            side(&|u| 25.0 + 10.0 * gain * (2.0 * PI * u + PI).cos()),
        )
        .unwrap();
    }
    a
}

/// Joint torques (N·m) of matching shape: hip, knee, ankle moments per kg times mass.
fn torque_curves(t: &[f64], cycle: f64, mass: f64, gain: f64) -> Table {
    let mut a = Table::new();
    a.push("time_s", t.to_vec()).unwrap();
    let g = |u: f64, c: f64, w: f64| (-((u - c) / w).powi(2)).exp();
    for (s, off) in [("r", 0.0), ("l", 0.5)] {
        let side = |f: &dyn Fn(f64) -> f64| {
            t.iter()
                .map(|&x| mass * f((x / cycle - off).rem_euclid(1.0)))
                .collect::<Vec<f64>>()
        };
        a.push(
            format!("hip_flexion_{s}_moment"),
            side(&|u| 0.7 * gain * g(u, 0.08, 0.08) - 0.8 * g(u, 0.5, 0.1)),
        )
        .unwrap();
        a.push(
            format!("knee_angle_{s}_moment"),
            side(&|u| 0.5 * g(u, 0.15, 0.06) - 0.3 * g(u, 0.45, 0.08)),
        )
        .unwrap();
        a.push(
            format!("ankle_angle_{s}_moment"),
            side(&|u| -1.45 * gain * g(u, 0.48, 0.11)),
        )
        .unwrap();
    }
    a
}

fn trial(seed: u64, condition: &str, gain: f64, source: &str) -> (TrialData, f64, f64) {
    let s = demo_session(seed);
    let w = s.trials.iter().find(|t| t.name == "walk_normal").unwrap();
    let p = w.truth.params.clone().unwrap();
    let t = w.capture.markers.times_s();
    let forces = forces_from_columns(
        &w.truth.foot_grf,
        &[
            ("left_foot", ["left.fx", "left.fy", "left.fz"]),
            ("right_foot", ["right.fx", "right.fy", "right.fz"]),
        ],
    )
    .unwrap();
    let td = TrialData {
        name: format!("{}_{}", w.name, seed),
        condition: condition.into(),
        motion: MotionType::Normal,
        source: source.into(),
        mass_kg: s.mass_kg,
        height_m: s.height_m,
        markers: w.capture.markers.clone(),
        events: w.truth.events.clone(),
        forces: Some(forces),
        joint_angles: Some(angle_curves(&t, p.cycle_s, gain, seed as f64 * 0.3)),
        joint_torques: Some(torque_curves(&t, p.cycle_s, s.mass_kg, gain)),
        ..Default::default()
    };
    (td, s.mass_kg, s.height_m)
}

fn normative() -> Normative {
    // the unmodified generator shapes at 51 points, SD 4°
    let t: Vec<f64> = (0..51).map(|i| i as f64 / 50.0).collect();
    let a = angle_curves(&t, 1.0, 1.0, 0.0);
    let mut n = Normative {
        name: "synthetic band (generator shapes, SD 4°)".into(),
        ..Default::default()
    };
    for (name, col) in a.columns() {
        if name == "time_s" || !name.ends_with("_r") {
            continue;
        }
        let base = name.strip_suffix("_r").unwrap();
        n.curves.insert(
            base.into(),
            NormCurve {
                mean: col.iter().map(|v| v.to_degrees()).collect(),
                sd: vec![4.0; 51],
            },
        );
    }
    for name in ["pelvis_tilt", "pelvis_list", "pelvis_rotation"] {
        let col = a.get(name).unwrap();
        n.curves.insert(
            name.into(),
            NormCurve {
                mean: col.iter().map(|v| v.to_degrees()).collect(),
                sd: vec![2.0; 51],
            },
        );
    }
    n
}

fn find_chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("GAITLAB_CHROMIUM") {
        return PathBuf::from(p);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"] {
        for dir in std::env::split_paths(&path) {
            let c = dir.join(name);
            if c.is_file() {
                return c;
            }
        }
    }
    panic!(
        "headless Chromium is required for this test and was not found on PATH (chromium, chromium-browser, google-chrome); \
         install it (Debian: apt-get install -y chromium) or set GAITLAB_CHROMIUM"
    );
}

/// Run chromium with `args` on `url`, killing it after 90 s. Returns (stdout, stderr).
fn chromium(bin: &Path, profile: &Path, args: &[String], url: &str) -> (String, String) {
    let mut cmd = Command::new(bin);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .args(args)
    .arg(url)
    .stdin(Stdio::null())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    let child = cmd
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
    let id = child.id();
    let start = Instant::now();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    loop {
        if let Ok(out) = rx.try_recv() {
            let out = out.expect("chromium output");
            let so = String::from_utf8_lossy(&out.stdout).into_owned();
            let se = String::from_utf8_lossy(&out.stderr).into_owned();
            assert!(out.status.success(), "chromium failed ({}):\n{se}", out.status);
            return (so, se);
        }
        if start.elapsed() > Duration::from_secs(90) {
            let _ = Command::new("kill").arg("-9").arg(id.to_string()).status();
            panic!("chromium did not finish within 90 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Console messages chromium logged on stderr (`CONSOLE(...)` / `CONSOLE:` lines).
fn console_lines(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .filter(|l| l.contains("CONSOLE"))
        .map(|l| l.to_string())
        .collect()
}

const PROBE: &str = r#"<script>
(function(){
  var errs = [];
  function note(m){ errs.push(String(m)); document.documentElement.setAttribute('data-page-errors', errs.join(' | ')); }
  window.addEventListener('error', function(e){ note(e.message || ('resource failed: ' + ((e.target && (e.target.src || e.target.href)) || '?'))); }, true);
  window.addEventListener('unhandledrejection', function(e){ note('unhandled rejection: ' + e.reason); });
  var ce = console.error; console.error = function(){ note('console.error: ' + Array.prototype.join.call(arguments, ' ')); ce.apply(console, arguments); };
  document.documentElement.setAttribute('data-page-errors', '');
  window.addEventListener('load', function(){ document.documentElement.setAttribute('data-loaded', '1'); console.log('gaitlab-probe-loaded'); });
})();
</script>"#;

#[test]
fn report_renders_in_headless_chromium() {
    let bin = find_chromium();
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let dir = base.join(format!("report_test_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    let cfg = ParamConfig {
        normative: Some(normative()),
        ..Default::default()
    };
    let (t0, mass, height) = trial(1, "PASS", 1.0, "experiment");
    let (t0b, _, _) = trial(2, "PASS", 1.0, "experiment");
    let (t1, _, _) = trial(5, "ACT40", 1.18, "experiment");
    let (t2, _, _) = trial(6, "ACT40", 1.12, "prediction");
    let params: Vec<TrialParameters> = [&t0, &t0b, &t1, &t2]
        .iter()
        .map(|t| parameters(t, &cfg).unwrap())
        .collect();
    let ch = changes(&params, "PASS");
    assert!(ch.iter().any(|c| c.key == "speed" && c.condition == "ACT40"));
    let meta = ReportMeta {
        subject_id: "demo01".into(),
        session: "synthetic demo".into(),
        date: "2024-05-17".into(),
        mass_kg: mass,
        height_m: height,
        notes: vec![
            "Joint angles and torques in this test are generated curves, not inverse kinematics or dynamics.".into(),
        ],
        contact: vec![],
    };
    let rcfg = ReportConfig::default();
    let html = render_html(&meta, &params, &rcfg);

    // self-contained: no scripts, links, images or URLs except the SVG namespace
    assert!(!html.contains("<script"), "the report must not need scripts");
    assert!(!html.contains("<link") && !html.contains("<img") && !html.contains("@import") && !html.contains("url("));
    let urls: Vec<&str> = html
        .match_indices("http")
        .map(|(i, _)| &html[i..(i + 40).min(html.len())])
        .filter(|s| !s.starts_with("http://www.w3.org/2000/svg"))
        .collect();
    assert!(urls.is_empty(), "network references: {urls:?}");
    assert!(html.contains("@media print") && html.contains("size: A4"));

    // CSV and tables
    let csv = parameters_csv(&params);
    std::fs::write(dir.join("parameters.csv"), &csv).unwrap();
    std::fs::write(dir.join("changes.csv"), changes_csv(&ch)).unwrap();
    assert!(csv.lines().next().unwrap().starts_with("trial,condition,source"));
    let ct = curves_table(&params[0]);
    assert_eq!(ct.n_rows(), 101);
    assert!(ct.get("hip_flexion_r.mean").is_some());

    let with_probe = html.replacen("<head>", &format!("<head>\n{PROBE}"), 1);
    let page = dir.join("report.html");
    std::fs::write(&page, &with_probe).unwrap();
    std::fs::write(base.join("report.html"), &html).unwrap();
    let url = format!("file://{}", page.display());

    let profile = dir.join("profile-dom");
    std::fs::create_dir_all(&profile).unwrap();
    let (dom, stderr) = chromium(
        &bin,
        &profile,
        &["--dump-dom".into(), "--virtual-time-budget=5000".into()],
        &url,
    );
    std::fs::write(dir.join("dom.html"), &dom).unwrap();
    assert!(
        dom.contains("data-loaded=\"1\""),
        "page did not finish loading; stderr:\n{stderr}"
    );
    assert!(
        dom.contains("data-page-errors=\"\""),
        "page errors: {}",
        dom.split("data-page-errors=\"")
            .nth(1)
            .unwrap_or("")
            .split('"')
            .next()
            .unwrap_or("")
    );
    let console = console_lines(&stderr);
    let bad: Vec<&String> = console.iter().filter(|l| !l.contains("gaitlab-probe-loaded")).collect();
    assert!(bad.is_empty(), "console messages: {bad:#?}");
    for id in [
        "report-header",
        "patient",
        "summary",
        "stp-table",
        "spatial-table",
        "kinematic-table",
        "kinetic-table",
        "fig-changes",
        "changes-table",
        "fig-placements",
        "fig-angles",
        "fig-torques",
        "fig-grf",
        "fig-map",
        "definitions",
    ] {
        assert!(dom.contains(&format!("id=\"{id}\"")), "DOM lacks #{id}");
    }
    for key in [
        "hip_flexion_l",
        "hip_flexion_r",
        "knee_angle_r",
        "pelvis_tilt",
        "lumbar_bending",
        "ankle_angle_r_moment",
        "right_foot.vertical",
        "left_foot.ap",
    ] {
        assert!(
            dom.contains(&format!("data-key=\"{key}\"")),
            "DOM lacks the {key} panel"
        );
    }
    let n_svg = dom.matches("<svg").count();
    println!(
        "DOM: {} bytes, {n_svg} SVG figures, {} console lines",
        dom.len(),
        console.len()
    );
    assert!(n_svg >= 30, "{n_svg} SVG figures");
    for text in [
        "Stride length",
        "Cadence",
        "Double support",
        "Symmetry index",
        "GPS",
        "Δ vs PASS",
        "100*(R-L)/(0.5*(R+L))",
    ] {
        assert!(dom.contains(text), "DOM lacks '{text}'");
    }

    let shot = base.join("report_page1.png");
    let _ = std::fs::remove_file(&shot);
    let profile = dir.join("profile-shot");
    std::fs::create_dir_all(&profile).unwrap();
    let (_, stderr) = chromium(
        &bin,
        &profile,
        &[
            format!("--screenshot={}", shot.display()),
            "--window-size=1240,1754".into(),
            "--virtual-time-budget=5000".into(),
        ],
        &url,
    );
    let png =
        std::fs::read(&shot).unwrap_or_else(|e| panic!("no screenshot at {} ({e}); stderr:\n{stderr}", shot.display()));
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    println!("screenshot {} ({w}×{h}, {} bytes)", shot.display(), png.len());
    assert_eq!((w, h), (1240, 1754));
    assert!(
        png.len() > 60_000,
        "screenshot suspiciously small ({} bytes): blank page?",
        png.len()
    );
    let _ = std::fs::remove_dir_all(dir.join("profile-dom"));
    let _ = std::fs::remove_dir_all(dir.join("profile-shot"));
}
