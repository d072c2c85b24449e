//! The C3D reader and force-plate maths against ezc3d 1.7.2's readings
//! (`shared/data/c3d/_ezc3d_reference/*.json`), plus SGI/MIPS twins, the corrupt file and
//! truncation/garbage robustness.

mod common;

use gaitlab_mocap::c3d::{self, C3dFile, ErrorKind};
use gaitlab_mocap::forceplate;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn data_dir() -> Option<PathBuf> {
    common::shared_data("the C3D reference tests")
}

fn find_c3d(root: &Path, name: &str) -> Option<PathBuf> {
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).ok()?.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().and_then(|n| n.to_str()) == Some(name) {
                return Some(p);
            }
        }
    }
    None
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1.0)
}

fn num(v: &Value) -> Option<f64> {
    v.as_f64()
}

/// Flatten ezc3d's nested parameter value (numpy, first index = first C3D dimension) to file
/// order (first dimension fastest).
fn flatten_fortran(v: &Value) -> Vec<Value> {
    fn shape(v: &Value) -> Vec<usize> {
        match v {
            Value::Array(a) if !a.is_empty() => {
                let mut s = vec![a.len()];
                s.extend(shape(&a[0]));
                s
            }
            Value::Array(_) => vec![0],
            _ => vec![],
        }
    }
    let sh = shape(v);
    let total: usize = sh.iter().product();
    let mut out = Vec::with_capacity(total);
    for lin in 0..total {
        let mut rem = lin;
        let mut cur = v;
        let mut idx = Vec::new();
        for &s in &sh {
            idx.push(rem % s);
            rem /= s;
        }
        for i in idx {
            cur = &cur[i];
        }
        out.push(cur.clone());
    }
    out
}

struct Report {
    file: String,
    failures: Vec<String>,
    checks: usize,
}

impl Report {
    fn check(&mut self, ok: bool, what: impl FnOnce() -> String) {
        self.checks += 1;
        if !ok && self.failures.len() < 40 {
            self.failures.push(format!("{}: {}", self.file, what()));
        }
    }
}

fn check_file(json: &Value, f: &C3dFile, r: &mut Report) {
    let name = r.file.clone();
    let hp = &json["header"]["points"];
    let ha = &json["header"]["analogs"];
    let phasespace = name.starts_with("phasespace");
    // ezc3d reads these two with a frame layout that contradicts their headers (evart: 16 analog
    // samples per frame from ANALOG:RATE / POINT:RATE instead of the header's 17; type1.C3D: no
    // analogs because ANALOG:RATE is 0, although the header declares 6 channels); its values are
    // right only at frame 0. Those files get frame-0 and plausibility checks instead.
    let misread = name == "evart.c3d" || name == "type1.C3D";
    // --- header / counts / rates
    if phasespace {
        // ezc3d drops the 40 points of this parameter-less file; we read them from the header
        r.check(f.n_points() == 40 && hp["size"] == 0, || {
            format!("phasespace points {}", f.n_points())
        });
    } else {
        r.check(hp["size"].as_u64() == Some(f.n_points() as u64), || {
            format!("points size {} vs {}", f.n_points(), hp["size"])
        });
    }
    let ff = hp["first_frame"].as_i64().unwrap();
    let lf = hp["last_frame"].as_i64().unwrap();
    r.check(f.first_frame as i64 - 1 == ff, || {
        format!("first frame {} vs ezc3d 0-based {ff}", f.first_frame)
    });
    if !phasespace && (f.n_points() > 0 || f.n_analog_channels() > 0) {
        let nref = json["points"]["n_frames"].as_u64().unwrap_or((lf - ff + 1) as u64);
        r.check(f.n_frames as u64 == nref, || {
            format!("n_frames {} vs {nref}", f.n_frames)
        });
    }
    let prate = hp["frame_rate"].as_f64().unwrap();
    if prate > 0.0 {
        r.check(close(f.point_rate, prate, 1e-6), || {
            format!("point rate {} vs {prate}", f.point_rate)
        });
    }
    if name != "type1.C3D" {
        r.check(ha["size"].as_u64() == Some(f.n_analog_channels() as u64), || {
            format!("analog size {} vs {}", f.n_analog_channels(), ha["size"])
        });
    }
    let arate = ha["frame_rate"].as_f64().unwrap();
    if arate > 0.0 && !misread {
        r.check(close(f.analog_rate, arate, 1e-6), || {
            format!("analog rate {} vs {arate}", f.analog_rate)
        });
    }

    // --- parameters: every one we read must equal ezc3d's (type and values)
    if let Some(groups) = json["parameters"].as_object() {
        for (gname, params) in groups {
            for (pname, pv) in params.as_object().unwrap() {
                let Some(ours) = f.param(gname, pname) else {
                    // ezc3d adds mandatory parameters that are not in the file
                    continue;
                };
                // ezc3d rewrites POINT:FRAMES to the frames it read, and ANALOG:USED to 0 when it drops the analogs
                if gname == "POINT" && pname == "FRAMES" {
                    let v = flatten_fortran(&pv["value"])
                        .first()
                        .and_then(|v| v.as_f64())
                        .unwrap_or(-1.0);
                    r.check(Some(v) == ours.first() || v as usize == f.n_frames, || {
                        format!("POINT:FRAMES {v}")
                    });
                    continue;
                }
                if name == "type1.C3D" && gname == "ANALOG" && pname == "USED" {
                    continue;
                }
                let t = pv["type"].as_i64().unwrap();
                r.check(i64::from(ours.type_code()) == t, || {
                    format!("{gname}:{pname} type {} vs {t}", ours.type_code())
                });
                let flat = flatten_fortran(&pv["value"]);
                if t == -1 {
                    let refs: Vec<String> = flat
                        .iter()
                        .map(|v| v.as_str().unwrap_or("").trim().to_string())
                        .collect();
                    let mine = ours.strings();
                    r.check(refs == mine, || format!("{gname}:{pname} strings {mine:?} vs {refs:?}"));
                } else {
                    let mine = ours.f64s();
                    let ok = mine.len() == flat.len()
                        && mine
                            .iter()
                            .zip(&flat)
                            .all(|(a, b)| b.as_f64().is_some_and(|b| close(*a, b, 1e-6)));
                    r.check(ok, || {
                        format!(
                            "{gname}:{pname} values {:?} vs {:?}",
                            &mine[..mine.len().min(8)],
                            &flat[..flat.len().min(8)]
                        )
                    });
                }
            }
        }
    }

    // --- points
    let pts = &json["points"];
    if !phasespace && f.n_points() > 0 {
        let labels: Vec<String> = pts["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        r.check(labels == f.point_labels, || {
            format!("labels {:?} vs {:?}", f.point_labels, labels)
        });
        let np = f.n_points();
        for (k, frame) in pts["frames"].as_object().unwrap() {
            let fr: usize = k.parse().unwrap();
            if misread && fr != 0 {
                continue;
            }
            for (m, p) in frame.as_array().unwrap().iter().enumerate() {
                let ours = f.points[fr * np + m];
                for a in 0..3 {
                    let ok = match num(&p[a]) {
                        None => ours[a].is_nan(),
                        Some(v) => close(ours[a], v, 1e-4),
                    };
                    r.check(ok, || {
                        format!(
                            "point {m} ({}) frame {fr} axis {a}: {} vs {}",
                            f.point_labels[m], ours[a], p[a]
                        )
                    });
                }
            }
        }
        if misread {
            // our reading is continuous: frame-to-frame marker displacements are small (a wrong
            // frame layout makes them hundreds of mm from the first frames on)
            let mut jumps = Vec::new();
            for m in 0..np {
                for fr in 1..f.n_frames {
                    let (a, b) = (f.points[(fr - 1) * np + m], f.points[fr * np + m]);
                    if a.iter().chain(&b).all(|v| v.is_finite()) {
                        jumps.push(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt());
                    }
                }
            }
            jumps.sort_by(f64::total_cmp);
            let p99 = jumps[jumps.len() * 99 / 100];
            let big = jumps.iter().filter(|&&j| j > 50.0).count();
            eprintln!(
                "{name}: {} marker steps, median {:.2} mm, p99 {p99:.2} mm, max {:.1} mm, {big} over 50 mm",
                jumps.len(),
                jumps[jumps.len() / 2],
                jumps[jumps.len() - 1]
            );
            // walking: median ~1-2 m/s, max below 9 m/s (150 mm at 60 Hz)
            r.check(jumps[jumps.len() / 2] < 30.0 && jumps[jumps.len() - 1] < 150.0, || {
                format!("marker steps p99 {p99} mm, {big} over 50 mm")
            });
            return;
        }
        let mut n_nan = 0;
        for (m, mean) in pts["nanmean_xyz"].as_array().unwrap().iter().enumerate() {
            for a in 0..3 {
                let vals: Vec<f64> = (0..f.n_frames)
                    .map(|fr| f.points[fr * np + m][a])
                    .filter(|v| !v.is_nan())
                    .collect();
                let mine = vals.iter().sum::<f64>() / vals.len() as f64;
                let ok = match num(&mean[a]) {
                    None => vals.is_empty(),
                    Some(v) => close(mine, v, 1e-4),
                };
                r.check(ok, || format!("point {m} mean axis {a}: {mine} vs {}", mean[a]));
            }
        }
        for p in &f.points {
            n_nan += p.iter().filter(|v| v.is_nan()).count();
        }
        if let Some(nn) = pts["n_nan"].as_u64() {
            r.check(n_nan as u64 == nn, || format!("NaN count {n_nan} vs {nn}"));
        }
    }

    // --- analogs (channels without SCALE/OFFSET entries are undefined in ezc3d: skipped)
    let an = &json["analogs"];
    if f.n_analog_channels() > 0 {
        let labels: Vec<String> = an["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        r.check(labels == f.analog_labels, || {
            format!("analog labels {:?} vs {labels:?}", f.analog_labels)
        });
        r.check(an["n_samples"].as_u64() == Some(f.analogs[0].len() as u64), || {
            format!("analog samples {} vs {}", f.analogs[0].len(), an["n_samples"])
        });
        let defined = |c: usize| {
            let s = f.param("ANALOG", "SCALE").map_or(0, |p| p.f64s().len())
                + f.param("ANALOG", "SCALE2").map_or(0, |p| p.f64s().len());
            let o = f.param("ANALOG", "OFFSET").map_or(0, |p| p.f64s().len())
                + f.param("ANALOG", "OFFSET2").map_or(0, |p| p.f64s().len());
            c < s && c < o
        };
        for (k, vals) in an["samples"].as_object().unwrap() {
            let s: usize = k.parse().unwrap();
            for (c, v) in vals.as_array().unwrap().iter().enumerate() {
                if !defined(c) {
                    continue;
                }
                let ok = match num(v) {
                    None => f.analogs[c][s].is_nan(),
                    Some(v) => close(f.analogs[c][s], v, 1e-5),
                };
                r.check(ok, || format!("analog {c} sample {s}: {} vs {v}", f.analogs[c][s]));
            }
        }
        for (c, m) in an["mean"].as_array().unwrap().iter().enumerate() {
            if !defined(c) {
                continue;
            }
            let mine = f.analogs[c].iter().sum::<f64>() / f.analogs[c].len() as f64;
            let ok = num(m).map_or(mine.is_nan(), |v| close(mine, v, 1e-5));
            r.check(ok, || format!("analog {c} mean {mine} vs {m}"));
        }
    }

    // --- events
    if let (Some(l), Some(t)) = (
        json["parameters"]["EVENT"]["LABELS"]["value"].as_array(),
        json["parameters"]["EVENT"]["TIMES"]["value"].as_array(),
    ) {
        let times = flatten_fortran(&Value::Array(t.clone()));
        let mut refs: Vec<(String, f64)> = l
            .iter()
            .enumerate()
            .map(|(i, s)| {
                (
                    s.as_str().unwrap().to_string(),
                    times[2 * i].as_f64().unwrap() * 60.0 + times[2 * i + 1].as_f64().unwrap(),
                )
            })
            .collect();
        refs.sort_by(|a, b| a.1.total_cmp(&b.1));
        r.check(refs.len() == f.events.len(), || {
            format!("{} events vs {}", f.events.len(), refs.len())
        });
        for (e, (lab, t)) in f.events.iter().zip(&refs) {
            r.check(&e.label == lab && (e.time_s - t).abs() < 1e-5, || {
                format!("event {e:?} vs {lab} {t}")
            });
        }
    }

    // --- force platforms
    let (plates, perrs) = f.force_plates();
    let (pd, msgs) = f.plate_data();
    if let Some(fps) = json["force_platforms"].as_array() {
        r.check(plates.len() == fps.len() && perrs.is_empty(), || {
            format!("{} plates vs {} ({perrs:?})", plates.len(), fps.len())
        });
        let lu = f.length_unit_m();
        for (i, fp) in fps.iter().enumerate() {
            let Some(plate) = plates.get(i) else { continue };
            let w = &pd.plates[i];
            let n = fp["n_samples"].as_u64().unwrap() as usize;
            r.check(w.force_n.len() == n || (n == 0 && w.force_n.is_empty()), || {
                format!("plate {i} samples {} vs {n}", w.force_n.len())
            });
            let vert = forceplate::vertical_axis(plate);
            // ezc3d's type-1 moment has the opposite sign (documented in forceplate.rs)
            let msign = if plate.plate_type == 1 { -1.0 } else { 1.0 };
            for (k, at) in fp["at"].as_object().unwrap() {
                let s: usize = k.parse().unwrap();
                for a in 0..3 {
                    let fr = at["force"][a].as_f64().unwrap();
                    r.check(close(w.force_n[s][a], fr, 1e-5), || {
                        format!("plate {i} sample {s} force[{a}] {} vs {fr}", w.force_n[s][a])
                    });
                    let mr = at["moment"][a].as_f64().unwrap() * lu * msign;
                    r.check(close(w.moment_nm[s][a], mr, 1e-5), || {
                        format!("plate {i} sample {s} moment[{a}] {} vs {mr}", w.moment_nm[s][a])
                    });
                    let ok = match at["cop"][a].as_f64() {
                        None => w.cop_m[s][a].is_nan(),
                        Some(c) => close(w.cop_m[s][a], c * lu, 1e-5),
                    };
                    r.check(ok, || {
                        format!(
                            "plate {i} sample {s} cop[{a}] {} vs {} (×{lu})",
                            w.cop_m[s][a], at["cop"][a]
                        )
                    });
                }
                let ok = match at["Tz"][vert].as_f64() {
                    None => w.tz_nm[s].is_nan(),
                    Some(t) => close(w.tz_nm[s], t * lu, 1e-5),
                };
                r.check(ok, || {
                    format!(
                        "plate {i} sample {s} tz {} vs Tz[{vert}] {} (×{lu})",
                        w.tz_nm[s], at["Tz"][vert]
                    )
                });
            }
        }
        r.check(msgs.is_empty(), || format!("plate messages {msgs:?}"));
    }
}

#[test]
fn every_reference_file_matches_ezc3d() {
    let Some(root) = data_dir() else { return };
    let refdir = root.join("c3d/_ezc3d_reference");
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&refdir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    let mut all_fail = Vec::new();
    let mut summary = Vec::new();
    for j in entries {
        let json: Value = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
        let name = json["file"].as_str().unwrap().to_string();
        let path = find_c3d(&root.join("c3d"), &name).unwrap_or_else(|| panic!("{name} not found"));
        let res = C3dFile::open(&path);
        if let Some(e) = json.get("error") {
            match (&res, name.as_str()) {
                (Err(err), "bad_parameter_section.c3d") => {
                    summary.push(format!("{name}: Err as expected: {err}"));
                }
                (Ok(f), _) if e.as_str().unwrap_or("").contains("MIPS") => {
                    summary.push(format!(
                        "{name}: ezc3d cannot read SGI/MIPS; read OK ({} points, {} frames) — twins checked separately",
                        f.n_points(),
                        f.n_frames
                    ));
                }
                _ => all_fail.push(format!(
                    "{name}: ezc3d error {e}, ours {:?}",
                    res.as_ref().map(|f| f.n_frames)
                )),
            }
            continue;
        }
        let f = match res {
            Ok(f) => f,
            Err(e) => {
                all_fail.push(format!("{name}: read failed: {e}"));
                continue;
            }
        };
        let mut r = Report {
            file: name.clone(),
            failures: Vec::new(),
            checks: 0,
        };
        check_file(&json, &f, &mut r);
        summary.push(format!(
            "{name}: {} checks, {} failures{}",
            r.checks,
            r.failures.len(),
            if f.warnings.is_empty() {
                String::new()
            } else {
                format!(" (warnings: {:?})", f.warnings)
            }
        ));
        all_fail.extend(r.failures);
        // the high-level reader must not fail either
        c3d::read(&path).unwrap();
    }
    for s in &summary {
        eprintln!("{s}");
    }
    assert!(
        all_fail.is_empty(),
        "{} mismatches:\n{}",
        all_fail.len(),
        all_fail.join("\n")
    );
}

fn twin(root: &Path, a: &str, b: &str) {
    let fa = C3dFile::open(root.join(a)).unwrap();
    let fb = C3dFile::open(root.join(b)).unwrap();
    assert_eq!(fa.point_labels, fb.point_labels, "{a} vs {b}");
    assert_eq!(fa.n_frames, fb.n_frames);
    assert_eq!(fa.analog_labels, fb.analog_labels);
    assert!((fa.point_rate - fb.point_rate).abs() < 1e-9 && (fa.analog_rate - fb.analog_rate).abs() < 1e-9);
    for (p, q) in fa.points.iter().zip(&fb.points) {
        for k in 0..3 {
            assert!(
                (p[k].is_nan() && q[k].is_nan()) || close(p[k], q[k], 1e-6),
                "{a} vs {b}: {p:?} vs {q:?}"
            );
        }
    }
    for (c, d) in fa.analogs.iter().zip(&fb.analogs) {
        for (x, y) in c.iter().zip(d) {
            assert!(close(*x, *y, 1e-6), "{a} vs {b} analog {x} vs {y}");
        }
    }
    assert_eq!(fa.events, fb.events);
    let (pa, _) = fa.plate_data();
    let (pb, _) = fb.plate_data();
    assert_eq!(pa.plates.len(), pb.plates.len());
    for (wa, wb) in pa.plates.iter().zip(&pb.plates) {
        for (x, y) in wa.force_n.iter().zip(&wb.force_n) {
            for k in 0..3 {
                assert!(close(x[k], y[k], 1e-6));
            }
        }
    }
}

#[test]
fn sgi_mips_files_equal_their_intel_and_dec_twins() {
    let Some(root) = data_dir() else { return };
    let d = root.join("c3d/c3d.org_via_c3dio/sample_01");
    twin(&d, "Eb015si.c3d", "Eb015pi.c3d");
    twin(&d, "Eb015si.c3d", "Eb015vi.c3d");
    twin(&d, "Eb015sr.c3d", "Eb015pr.c3d");
    twin(&d, "Eb015sr.c3d", "Eb015vr.c3d");
    // integer vs float storage of the same capture agree to the integer resolution
    let fi = C3dFile::open(d.join("Eb015pi.c3d")).unwrap();
    let fr = C3dFile::open(d.join("Eb015pr.c3d")).unwrap();
    let mut worst: f64 = 0.0;
    for (p, q) in fi.points.iter().zip(&fr.points) {
        for k in 0..3 {
            if !p[k].is_nan() && !q[k].is_nan() {
                worst = worst.max((p[k] - q[k]).abs());
            }
        }
    }
    assert!(
        worst <= fi.point_scale.abs() * 0.51 + 1e-9,
        "int vs real differ by {worst}"
    );
}

#[test]
fn macsample_sgi_integer_reads() {
    let Some(root) = data_dir() else { return };
    let f = C3dFile::open(root.join("c3d/c3d.org_via_c3dio/sample_06/MACsample.c3d")).unwrap();
    assert_eq!(f.processor, c3d::Processor::Mips);
    assert_eq!(f.n_points(), 33);
    assert_eq!(f.n_frames, 180);
    assert_eq!(f.n_analog_channels(), 16);
    assert!((f.point_rate - 60.0).abs() < 1e-9);
    let finite: Vec<f64> = f
        .points
        .iter()
        .flat_map(|p| p.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    assert!(
        !finite.is_empty() && finite.iter().all(|v| v.abs() < 1e4),
        "implausible coordinates"
    );
    let cap = c3d::read(root.join("c3d/c3d.org_via_c3dio/sample_06/MACsample.c3d")).unwrap();
    assert_eq!(cap.markers.labels.len(), 33);
}

#[test]
fn corrupt_parameter_section_is_a_clear_error() {
    let Some(root) = data_dir() else { return };
    let p = root.join("c3d/c3d.org_via_c3dio/sample_18/bad_parameter_section.c3d");
    let e = c3d::read(&p).unwrap_err();
    assert_eq!(e.kind, ErrorKind::CorruptParameters);
    let msg = e.to_string();
    assert!(
        msg.contains("bad_parameter_section.c3d") && msg.contains("parameter section"),
        "{msg}"
    );
    eprintln!("{msg}");
}

#[test]
fn wrong_magic_and_tiny_files_are_errors() {
    let mut b = vec![0u8; 1024];
    b[0] = 2;
    b[1] = 0x51;
    let e = c3d::read_bytes(&b, "x.c3d").unwrap_err();
    assert_eq!(e.kind, ErrorKind::NotC3d);
    assert!(e.to_string().starts_with("x.c3d: byte 2"), "{e}");
    assert_eq!(
        c3d::read_bytes(&[], "empty.c3d").unwrap_err().kind,
        ErrorKind::Truncated
    );
    b[1] = 0x50;
    assert_eq!(c3d::read_bytes(&b, "x.c3d").unwrap_err().kind, ErrorKind::NotC3d);
    // processor byte 0
}

#[test]
fn truncated_and_garbled_files_never_panic() {
    let Some(root) = data_dir() else { return };
    let files = [
        "c3d/c3d.org_via_c3dio/sample_10/TYPE-2.C3D",
        "c3d/ezc3d-testFiles/FP_Type3.c3d",
        "c3d/ezc3d-testFiles/Optotrak.c3d",
        "c3d/c3d.org_via_c3dio/sample_01/Eb015si.c3d",
        "c3d/c3d.org_via_c3dio/sample_28/type1.C3D",
    ];
    let mut n_err = 0;
    let mut n = 0;
    for f in files {
        let bytes = std::fs::read(root.join(f)).unwrap();
        // truncations: every byte in the header/parameter region, then coarser
        let mut cuts: Vec<usize> = (0..bytes.len().min(6000)).step_by(7).collect();
        cuts.extend((6000..bytes.len()).step_by(997));
        for cut in cuts {
            n += 1;
            let r = std::panic::catch_unwind(|| c3d::read_bytes(&bytes[..cut], f).map(|c| c.markers.n_frames));
            let r = r.unwrap_or_else(|_| panic!("panic on {f} truncated at {cut}"));
            if let Err(e) = r {
                n_err += 1;
                assert!(e.to_string().starts_with(f), "{e}");
            }
        }
        // garbage: deterministic byte corruption in the header and parameter section
        let mut state: u64 = 0x9e3779b97f4a7c15;
        for _ in 0..400 {
            let mut g = bytes.clone();
            for _ in 0..8 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let pos = (state >> 33) as usize % g.len().min(6000);
                g[pos] = (state >> 17) as u8;
            }
            n += 1;
            let r = std::panic::catch_unwind(|| c3d::read_bytes(&g, f).map(|c| c.plate_data.plates.len()));
            assert!(r.is_ok(), "panic on garbled {f}");
        }
    }
    eprintln!("{n} damaged inputs, {n_err} truncations rejected, no panic");
    assert!(n_err > 0);
}
