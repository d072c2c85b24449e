//! End-to-end: bad inputs give a one-line error naming the problem, a non-zero exit, and
//! leave nothing half-written in the cache.

mod common;
use common::*;

fn run_fails(args: &[&str]) -> String {
    let o = gaitlab().args(args).output().unwrap();
    assert!(!o.status.success(), "gaitlab {args:?} should fail");
    let e = stderr(&o);
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn unknown_config_key_is_named_with_its_line() {
    let (dir, s) = demo(11);
    let text = std::fs::read_to_string(&s).unwrap();
    std::fs::write(
        &s,
        text.replace("gap_max_frames = 10", "gap_max_frames = 10\ngap_max_frame = 3"),
    )
    .unwrap();
    let e = run_fails(&["run", s.to_str().unwrap()]);
    let line = e.lines().find(|l| l.starts_with("error:")).unwrap();
    assert!(
        line.contains("session.toml:") && line.contains("sync.gap_max_frame: unknown field `gap_max_frame`"),
        "{e}"
    );
    assert!(!dir.path().join(".gaitlab/objects").exists());
}

#[test]
fn impossible_values_and_missing_files_are_rejected() {
    let (_dir, s) = demo(12);
    let text = std::fs::read_to_string(&s).unwrap();
    for (from, to, expect) in [
        ("mass_kg = ", "mass_kg = -", "subject.mass_kg"),
        (
            "files = [\"walk_normal.c3d\"]",
            "files = [\"nope.c3d\"]",
            "nope.c3d does not exist",
        ),
        ("cutoff_hz = 6.0 }", "cutoff_hz = 60.0 }\nrate_hz = 100.0", "Nyquist"),
        ("kind = \"walk\"", "kind = \"walking\"", "unknown variant `walking`"),
    ] {
        std::fs::write(&s, text.replacen(from, to, 1)).unwrap();
        let e = run_fails(&["run", s.to_str().unwrap()]);
        assert!(e.contains(expect), "expected '{expect}' in: {e}");
        assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    }
}

#[test]
fn cutoff_above_the_datas_nyquist_fails_the_trial() {
    let (dir, s) = demo(13);
    let text = std::fs::read_to_string(&s).unwrap();
    // plates are at 1000 Hz; 600 Hz is above their Nyquist
    std::fs::write(&s, text.replace("cutoff_hz = 6.0", "cutoff_hz = 600.0")).unwrap();
    let e = run_fails(&["run", s.to_str().unwrap()]);
    assert!(e.contains("sync.force_filter") && e.contains("Nyquist"), "{e}");
    assert_cache_consistent(&dir.path().join(".gaitlab"));
    assert!(!dir.path().join(".gaitlab/objects/sync").exists());
}

fn corrupt_and_run(seed: u64, edit: impl Fn(&mut Vec<u8>), expect: &[&str]) {
    let (dir, s) = demo(seed);
    let sp = s.to_str().unwrap();
    let f = dir.path().join("walk_normal.c3d");
    let mut b = std::fs::read(&f).unwrap();
    edit(&mut b);
    std::fs::write(&f, &b).unwrap();
    let o = gaitlab().args(["run", sp]).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    let line = e
        .lines()
        .find(|l| l.starts_with("error: ingest/walk_normal"))
        .unwrap_or_else(|| panic!("{e}"));
    for x in expect {
        assert!(line.contains(x), "expected '{x}' in: {line}");
    }
    assert!(!e.contains("panicked"), "{e}");
    // the other trials still ran; the broken trial's chain did not
    assert!(dir.path().join(".gaitlab/objects/events/walk_crutch").exists());
    assert!(!dir.path().join(".gaitlab/objects/ingest/walk_normal").exists());
    assert!(!dir.path().join(".gaitlab/objects/sync/walk_normal").exists());
    assert_cache_consistent(&dir.path().join(".gaitlab"));
}

#[test]
fn truncated_c3d_is_a_clear_error() {
    corrupt_and_run(14, |b| b.truncate(b.len() / 3), &["walk_normal.c3d"]);
}

#[test]
fn wrong_magic_byte_is_a_clear_error() {
    corrupt_and_run(15, |b| b[1] = 0x51, &["walk_normal.c3d"]);
}

#[test]
fn trc_with_a_missing_column_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let trc = dir.path().join("walk.trc");
    // header names 2 markers, rows carry only one marker's columns
    let text = "PathFileType\t4\t(X/Y/Z)\twalk.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
100\t100\t2\t2\tmm\t100\t1\t2\n\
Frame#\tTime\tRHEE\t\t\tLHEE\n\
\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
\n\
1\t0.00\t1\t2\t3\n\
2\t0.01\t1\t2\t3\n";
    std::fs::write(&trc, text).unwrap();
    let s = dir.path().join("session.toml");
    std::fs::write(
        &s,
        "[subject]\nid = \"x\"\nmass_kg = 70\nheight_m = 1.7\n\n[[trial]]\nname = \"w\"\nkind = \"walk\"\nfiles = [\"walk.trc\"]\n",
    )
    .unwrap();
    let e = run_fails(&["run", s.to_str().unwrap()]);
    let line = e
        .lines()
        .find(|l| l.starts_with("error: ingest/w"))
        .unwrap_or_else(|| panic!("{e}"));
    assert!(line.contains("walk.trc"), "{line}");
    assert!(!dir.path().join(".gaitlab/objects/ingest").exists());
}
