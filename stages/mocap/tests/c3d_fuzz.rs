//! Regression tests for the C3D inputs that fuzzing (tests/fuzz, afl.rs) found: each hand-built
//! file below reproduces one finding, and the reader must refuse or read it with a one-line
//! error naming the file and the item, without a panic, a hang or an allocation that the
//! file's size does not justify.

use gaitlab_mocap::c3d::{self, C3dFile, ErrorKind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// The largest single allocation of this test binary (tests of this file only read small
/// hand-built files: none needs more than a few MB).
static MAX_ONE: AtomicUsize = AtomicUsize::new(0);
struct Counting;
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        MAX_ONE.fetch_max(l.size(), Relaxed);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
}
#[global_allocator]
static ALLOC: Counting = Counting;

/// One parameter: (group id ≥ 1, name, type code, dims, data bytes).
type Param<'a> = (i8, &'a str, i8, Vec<u8>, Vec<u8>);

fn item(out: &mut Vec<u8>, id: i8, name: &str, body: &[u8], last: bool) {
    out.push(name.len() as u8);
    out.push(id as u8);
    out.extend_from_slice(name.as_bytes());
    let next: u16 = if last { 0 } else { 2 + body.len() as u16 };
    out.extend_from_slice(&next.to_le_bytes());
    out.extend_from_slice(body);
}

/// An Intel C3D: header words as given, groups `POINT` (1), `ANALOG` (2), `TRIAL` (3),
/// `FORCE_PLATFORM` (4) and the parameters, then `data` from the block after the parameters.
fn c3d_bytes(words: &[(usize, u16)], params: &[Param], data: &[u8]) -> Vec<u8> {
    let mut p = vec![1u8, 0x50, 0, 84];
    let groups = ["POINT", "ANALOG", "TRIAL", "FORCE_PLATFORM"];
    for (k, g) in groups.iter().enumerate() {
        item(&mut p, -(k as i8 + 1), g, &[0], params.is_empty() && k == 3);
    }
    for (k, (id, name, t, dims, raw)) in params.iter().enumerate() {
        let mut body = vec![*t as u8, dims.len() as u8];
        body.extend_from_slice(dims);
        body.extend_from_slice(raw);
        body.push(0);
        item(&mut p, *id, name, &body, k + 1 == params.len());
    }
    let n_blocks = p.len().div_ceil(512);
    p[2] = n_blocks as u8;
    p.resize(512 * n_blocks, 0);
    let mut h = vec![0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    let mut set = |w: usize, v: u16| h[2 * (w - 1)..2 * w].copy_from_slice(&v.to_le_bytes());
    set(9, 2 + n_blocks as u16); // data start block
    for &(w, v) in words {
        set(w, v);
    }
    h[12..16].copy_from_slice(&(-1.0f32).to_le_bytes()); // scale < 0: float storage
    h[20..24].copy_from_slice(&100.0f32.to_le_bytes()); // 100 Hz
    let mut out = h;
    out.extend(p);
    out.extend_from_slice(data);
    out
}

fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn assert_one_line(e: &c3d::C3dError, name: &str, item: &str) {
    let m = e.to_string();
    assert!(!m.contains('\n'), "{m}");
    assert!(m.starts_with(name), "{m}");
    assert!(m.contains(item), "{m}");
}

/// One float point over `frames` frames, (1, 2, 3) mm with residual 0.
fn point_frames(frames: usize) -> Vec<u8> {
    f32s(&[1.0, 2.0, 3.0, 0.0]).repeat(frames)
}

#[test]
fn the_builder_makes_a_file_that_reads() {
    let b = c3d_bytes(&[(2, 1), (4, 1), (5, 3)], &[], &point_frames(3));
    let f = C3dFile::from_bytes(&b, "ok.c3d").unwrap();
    assert_eq!((f.n_frames, f.point_labels.len()), (3, 1));
    assert_eq!(f.points[2], [1.0, 2.0, 3.0]);
}

/// afl: nine dimensions of 255 overflowed the element count (a panic with overflow checks,
/// a wrapped count without).
#[test]
fn parameter_dimensions_that_overflow_are_a_corrupt_parameter() {
    let p = (1, "LABELS", -1, vec![255u8; 9], vec![]);
    let b = c3d_bytes(&[(2, 1), (4, 1), (5, 1)], &[p], &point_frames(1));
    let e = C3dFile::from_bytes(&b, "dims.c3d").unwrap_err();
    assert_eq!(e.kind, ErrorKind::CorruptParameters);
    assert_one_line(
        &e,
        "dims.c3d: parameter section, byte",
        "parameter LABELS: dimensions [255",
    );
}

/// Zero-width strings: 255^4 empty labels in a few bytes made `strings()` allocate ~100 GB.
#[test]
fn zero_width_string_arrays_cannot_claim_more_strings_than_the_file_holds() {
    let p = (1, "LABELS", -1, vec![0u8, 255, 255, 255, 255], vec![]);
    let b = c3d_bytes(&[(2, 1), (4, 1), (5, 1)], &[p], &point_frames(1));
    let e = c3d::read_bytes(&b, "wide.c3d").unwrap_err();
    assert_eq!(e.kind, ErrorKind::CorruptParameters);
    assert_one_line(
        &e,
        "wide.c3d",
        "parameter LABELS: dimensions [0, 255, 255, 255, 255] declare more data",
    );
    // a small zero-width array is still read: three empty labels
    let p = (1, "LABELS", -1, vec![0u8, 3], vec![]);
    let b = c3d_bytes(&[(2, 3), (4, 1), (5, 1)], &[p], &point_frames(3));
    let f = C3dFile::from_bytes(&b, "three.c3d").unwrap();
    assert_eq!(f.param("POINT", "LABELS").unwrap().strings(), vec![""; 3]);
}

/// FORCE_PLATFORM:USED = 1e9 with no TYPE made one error per declared plate (a hang, then
/// gigabytes of messages).
#[test]
fn a_huge_plate_count_without_types_is_one_error() {
    let p = (4, "USED", 4, vec![], f32s(&[1e9]));
    let b = c3d_bytes(&[(2, 1), (4, 1), (5, 2)], &[p], &point_frames(2));
    let f = C3dFile::from_bytes(&b, "plates.c3d").unwrap();
    let (plates, errs) = f.force_plates();
    assert!(plates.is_empty());
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_one_line(
        &errs[0],
        "plates.c3d: parameter FORCE_PLATFORM:TYPE",
        "has 0 values, plate 1 needs one",
    );
    assert_eq!(c3d::read_bytes(&b, "plates.c3d").unwrap().plate_data.plates.len(), 0);
}

/// No points, no analogs, header last frame 0xFFFF and POINT:FRAMES = 4e9: the reader took
/// 4e9 frames of nothing (a loop of 4e9 and a MarkerData claiming them).
#[test]
fn frames_of_no_data_keep_the_header_count() {
    let p = (1, "FRAMES", 4, vec![], f32s(&[4e9]));
    let b = c3d_bytes(&[(2, 0), (4, 1), (5, 0xFFFF)], &[p], &[]);
    let f = C3dFile::from_bytes(&b, "empty.c3d").unwrap();
    assert_eq!(f.n_frames, 0xFFFF);
    let t = (3, "ACTUAL_END_FIELD", 2, vec![2], vec![0xff, 0xff, 0xff, 0xff]);
    let s = (3, "ACTUAL_START_FIELD", 2, vec![2], vec![1, 0, 0, 0]);
    let b = c3d_bytes(&[(2, 0), (4, 1), (5, 0xFFFF)], &[s, t], &[]);
    assert_eq!(c3d::read_bytes(&b, "trial.c3d").unwrap().markers.n_frames, 0xFFFF);
}

/// 65535 analog samples per frame and no analog channel: an empty inner loop of 65535 per
/// frame (minutes for a 1 MB file without optimisation).
#[test]
fn samples_per_frame_without_channels_cost_nothing() {
    let frames = 20_000;
    let b = c3d_bytes(
        &[(2, 1), (3, 0), (10, 0xFFFF), (4, 1), (5, frames as u16)],
        &[],
        &point_frames(frames),
    );
    let t0 = std::time::Instant::now();
    let f = C3dFile::from_bytes(&b, "spf.c3d").unwrap();
    assert_eq!((f.n_frames, f.n_analog_channels()), (frames, 0));
    assert!(t0.elapsed().as_secs_f64() < 1.0, "{:?}", t0.elapsed());
}

/// 30000 parameters `LABELS`, `LABELS2` … `LABELS30000` in one group: merging them and
/// gathering the labels compared every name with every other (quadratic: seconds for a
/// 1 MB file, a hang for afl's 1 s limit).
#[test]
fn many_parameters_in_one_group_read_in_linear_time() {
    let n = 30_000;
    let names: Vec<String> = (1..=n)
        .map(|k| if k == 1 { "LABELS".into() } else { format!("LABELS{k}") })
        .collect();
    let params: Vec<Param> = names
        .iter()
        .enumerate()
        .map(|(k, name)| (1, name.as_str(), -1, vec![6], format!("M{:05}", k + 1).into_bytes()))
        .collect();
    let b = c3d_bytes(&[(2, 2), (4, 1), (5, 1)], &params, &point_frames(2));
    let t0 = std::time::Instant::now();
    let f = C3dFile::from_bytes(&b, "many.c3d").unwrap();
    let dt = t0.elapsed().as_secs_f64();
    assert_eq!(f.group("POINT").unwrap().params.len(), n);
    assert_eq!(f.point_labels, ["M00001", "M00002"]);
    assert_eq!(f.strings_multi("POINT", "LABELS").len(), n);
    assert!(dt < 1.0, "{dt} s");
}

/// afl (second c3d run): no points, one analog value per frame but 65535 samples per frame
/// (so no channel), 65535 frames: the reader reserved 65535 × 65535 samples (34 GB) for the
/// channels it did not have.
#[test]
fn frames_of_no_data_reserve_nothing() {
    let b = c3d_bytes(&[(2, 0), (3, 1), (10, 0xFFFF), (4, 1), (5, 0xFFFF)], &[], &[]);
    let f = C3dFile::from_bytes(&b, "nodata.c3d").unwrap();
    assert_eq!((f.n_frames, f.n_analog_channels(), f.points.len()), (0xFFFF, 0, 0));
    let max = MAX_ONE.load(Relaxed);
    assert!(max < 1 << 30, "largest allocation {max} bytes");
}
