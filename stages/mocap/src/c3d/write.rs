//! C3D writer: Intel processor, float storage.

use super::{C3dError, ErrorKind};
use crate::types::Capture;
use std::path::Path;

/// Length unit of the written points (POINT:UNITS) and plate geometry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LengthUnit {
    #[default]
    Millimetre,
    Metre,
}

impl LengthUnit {
    fn metres(self) -> f64 {
        match self {
            LengthUnit::Millimetre => 0.001,
            LengthUnit::Metre => 1.0,
        }
    }
    fn label(self) -> &'static str {
        match self {
            LengthUnit::Millimetre => "mm",
            LengthUnit::Metre => "m",
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct WriteOptions {
    pub units: LengthUnit,
}

/// Write `cap` (markers in metres, analogs, plates, events) as an Intel float C3D file.
/// Analog rate must be an integer multiple of the marker rate and the analog sample count
/// `frames × that multiple`. Plate moment channels must be in N·(point unit) (`N.mm` with the
/// default mm, `N.m` with [`LengthUnit::Metre`]); a channel labelled otherwise is an error.
pub fn write(path: impl AsRef<Path>, cap: &Capture, opts: &WriteOptions) -> Result<(), C3dError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let bytes = write_bytes(cap, opts, &name)?;
    std::fs::write(path, bytes).map_err(|e| C3dError {
        file: name,
        kind: ErrorKind::Io,
        at: "write".into(),
        message: e.to_string(),
    })
}

enum Val {
    Chars(Vec<String>),
    Ints(Vec<i16>, Vec<usize>),
    Floats(Vec<f32>, Vec<usize>),
}

struct Params {
    groups: Vec<(String, Vec<(String, Val)>)>,
}

impl Params {
    fn add(&mut self, group: &str, name: &str, v: Val) {
        if let Some(g) = self.groups.iter_mut().find(|g| g.0 == group) {
            g.1.push((name.to_string(), v));
        } else {
            self.groups.push((group.to_string(), vec![(name.to_string(), v)]));
        }
    }
    /// Strings, split into NAME, NAME2, … of at most 255 entries.
    fn strings(&mut self, group: &str, name: &str, v: &[String]) {
        if v.is_empty() {
            self.add(group, name, Val::Chars(Vec::new()));
        }
        for (k, chunk) in v.chunks(255).enumerate() {
            let n = if k == 0 {
                name.to_string()
            } else {
                format!("{name}{}", k + 1)
            };
            self.add(group, &n, Val::Chars(chunk.to_vec()));
        }
    }
    fn floats_1d(&mut self, group: &str, name: &str, v: &[f32]) {
        if v.is_empty() {
            self.add(group, name, Val::Floats(Vec::new(), vec![0]));
        }
        for (k, chunk) in v.chunks(255).enumerate() {
            let n = if k == 0 {
                name.to_string()
            } else {
                format!("{name}{}", k + 1)
            };
            self.add(group, &n, Val::Floats(chunk.to_vec(), vec![chunk.len()]));
        }
    }
    fn ints_1d(&mut self, group: &str, name: &str, v: &[i16]) {
        if v.is_empty() {
            self.add(group, name, Val::Ints(Vec::new(), vec![0]));
        }
        for (k, chunk) in v.chunks(255).enumerate() {
            let n = if k == 0 {
                name.to_string()
            } else {
                format!("{name}{}", k + 1)
            };
            self.add(group, &n, Val::Ints(chunk.to_vec(), vec![chunk.len()]));
        }
    }

    fn encode(&self) -> Vec<u8> {
        let mut items: Vec<Vec<u8>> = Vec::new();
        for (gi, (g, ps)) in self.groups.iter().enumerate() {
            let id = (gi + 1) as i8;
            let mut it = vec![g.len() as u8, (-id) as u8];
            it.extend(g.as_bytes());
            it.extend([0, 0, 0]); // next offset (patched), description length 0
            items.push(it);
            for (name, v) in ps {
                let mut it = vec![name.len() as u8, id as u8];
                it.extend(name.as_bytes());
                it.extend([0, 0]);
                match v {
                    Val::Chars(s) => {
                        let w = s.iter().map(|x| x.len()).max().unwrap_or(0).clamp(1, 255);
                        it.extend([0xff, 2, w as u8, s.len() as u8]);
                        for x in s {
                            let mut b: Vec<u8> = x.bytes().take(w).collect();
                            b.resize(w, b' ');
                            it.extend(b);
                        }
                    }
                    Val::Ints(d, dims) => {
                        it.extend([2, dims.len() as u8]);
                        it.extend(dims.iter().map(|&x| x as u8));
                        for x in d {
                            it.extend(x.to_le_bytes());
                        }
                    }
                    Val::Floats(d, dims) => {
                        it.extend([4, dims.len() as u8]);
                        it.extend(dims.iter().map(|&x| x as u8));
                        for x in d {
                            it.extend(x.to_le_bytes());
                        }
                    }
                }
                it.push(0); // description length
                items.push(it);
            }
        }
        let mut out = Vec::new();
        let n = items.len();
        for (k, mut it) in items.into_iter().enumerate() {
            let name_len = it[0] as usize;
            let next: u16 = if k + 1 == n {
                0
            } else {
                (it.len() - 2 - name_len) as u16
            };
            it[2 + name_len..4 + name_len].copy_from_slice(&next.to_le_bytes());
            out.extend(it);
        }
        out.push(0); // terminator
        out
    }
}

fn strict_length_unit(unit: &str) -> Option<f64> {
    let u: String = unit
        .chars()
        .filter(|c| c.is_ascii_alphabetic())
        .collect::<String>()
        .to_ascii_lowercase();
    if u.ends_with("mm") {
        Some(0.001)
    } else if u.ends_with("cm") {
        Some(0.01)
    } else if u.ends_with('m') {
        Some(1.0)
    } else {
        None
    }
}

/// Encode `cap` as C3D bytes; `name` is used in error messages.
pub fn write_bytes(cap: &Capture, opts: &WriteOptions, name: &str) -> Result<Vec<u8>, C3dError> {
    let err = |at: &str, m: String| C3dError {
        file: name.to_string(),
        kind: ErrorKind::Write,
        at: at.to_string(),
        message: m,
    };
    let mk = &cap.markers;
    let an = &cap.analogs;
    let lu = opts.units.metres();
    let n_points = mk.labels.len();
    let n_ch = an.samples.len();
    let n_samp = an.n_samples();
    if an.samples.iter().any(|c| c.len() != n_samp) {
        return Err(err("analogs", "channels have different lengths".into()));
    }
    if mk.xyz_m.len() != mk.n_frames * n_points {
        return Err(err(
            "markers",
            format!(
                "{} positions for {} frames × {} markers",
                mk.xyz_m.len(),
                mk.n_frames,
                n_points
            ),
        ));
    }
    let has_markers = n_points > 0 || mk.n_frames > 0;
    let point_rate = if mk.rate_hz > 0.0 { mk.rate_hz } else { an.rate_hz };
    if !(point_rate.is_finite() && point_rate > 0.0) {
        return Err(err("rates", "no positive marker or analog rate".into()));
    }
    let (spf, n_frames) = if n_ch == 0 {
        (0usize, mk.n_frames)
    } else {
        let ratio = an.rate_hz / point_rate;
        let spf = ratio.round();
        if !(spf >= 1.0 && (ratio - spf).abs() < 1e-6 * spf) {
            return Err(err(
                "rates",
                format!(
                    "analog rate {} is not an integer multiple of the point rate {point_rate}",
                    an.rate_hz
                ),
            ));
        }
        let spf = spf as usize;
        let n_frames = if has_markers { mk.n_frames } else { n_samp / spf };
        if n_samp != n_frames * spf {
            return Err(err(
                "analogs",
                format!("{n_samp} samples, expected {n_frames} frames × {spf}"),
            ));
        }
        (spf, n_frames)
    };
    if n_points > 65535 || n_ch * spf > 65535 {
        return Err(err(
            "header",
            format!(
                "{n_points} points / {} analog values per frame exceed 65535",
                n_ch * spf
            ),
        ));
    }
    if an.labels.len() != n_ch {
        return Err(err(
            "analogs",
            format!("{} labels for {n_ch} channels", an.labels.len()),
        ));
    }
    let start = mk.start_time_s.max(0.0);
    let first_frame = (start * point_rate).round() as usize + 1;
    let last_frame = first_frame + n_frames.max(1) - 1;
    let long = last_frame > 65535;
    if first_frame > 65535 && !long {
        return Err(err(
            "markers",
            format!("start time {start} s gives first frame {first_frame} > 65535"),
        ));
    }

    // plate channel unit checks
    for (i, p) in cap.plates.iter().enumerate() {
        let probe: &[usize] = match p.plate_type {
            2 | 4 => p.channels.get(3..6).unwrap_or(&[]),
            1 => p.channels.get(3..6).unwrap_or(&[]),
            _ => &[],
        };
        for &c in probe {
            if c >= n_ch {
                return Err(err(
                    &format!("plate {}", i + 1),
                    format!("channel {} does not exist ({n_ch} channels)", c + 1),
                ));
            }
            let u = an.units.get(c).map(String::as_str).unwrap_or("");
            if let Some(f) = strict_length_unit(u) {
                if (f - lu).abs() > 1e-12 {
                    return Err(err(
                        &format!("plate {}", i + 1),
                        format!(
                            "channel {} ({}) is in {u:?} but points will be in {}; plate moments must be in N·{}",
                            c + 1,
                            an.labels[c],
                            opts.units.label(),
                            opts.units.label()
                        ),
                    ));
                }
            }
        }
        if p.channels.iter().any(|&c| c >= n_ch) {
            return Err(err(&format!("plate {}", i + 1), format!("a channel index is ≥ {n_ch}")));
        }
    }

    let mut prm = Params { groups: Vec::new() };
    let frames_i16 = if n_frames <= 65535 { n_frames as u16 as i16 } else { -1 };
    // POINT
    prm.ints_1d("POINT", "USED", &[n_points as u16 as i16]);
    prm.ints_1d("POINT", "FRAMES", &[frames_i16]);
    prm.floats_1d("POINT", "SCALE", &[-1.0]);
    prm.floats_1d("POINT", "RATE", &[point_rate as f32]);
    prm.ints_1d("POINT", "DATA_START", &[0]); // patched below
    prm.strings("POINT", "UNITS", &[opts.units.label().to_string()]);
    prm.strings("POINT", "LABELS", &mk.labels);
    prm.strings("POINT", "DESCRIPTIONS", &vec![String::new(); n_points]);
    // ANALOG
    prm.ints_1d("ANALOG", "USED", &[n_ch as u16 as i16]);
    prm.strings("ANALOG", "LABELS", &an.labels);
    prm.strings("ANALOG", "DESCRIPTIONS", &vec![String::new(); n_ch]);
    prm.floats_1d("ANALOG", "GEN_SCALE", &[1.0]);
    prm.floats_1d("ANALOG", "SCALE", &vec![1.0; n_ch]);
    prm.ints_1d("ANALOG", "OFFSET", &vec![0; n_ch]);
    let mut units = an.units.clone();
    units.resize(n_ch, String::new());
    prm.strings("ANALOG", "UNITS", &units);
    prm.floats_1d("ANALOG", "RATE", &[if n_ch > 0 { an.rate_hz as f32 } else { 0.0 }]);
    // FORCE_PLATFORM
    let np = cap.plates.len();
    prm.ints_1d("FORCE_PLATFORM", "USED", &[np as i16]);
    if np > 0 {
        if np > 255 {
            return Err(err("plates", format!("{np} plates (255 at most)")));
        }
        prm.ints_1d(
            "FORCE_PLATFORM",
            "TYPE",
            &cap.plates.iter().map(|p| p.plate_type as i16).collect::<Vec<_>>(),
        );
        prm.add("FORCE_PLATFORM", "ZERO", Val::Ints(vec![0, 0], vec![2]));
        let corners: Vec<f32> = cap
            .plates
            .iter()
            .flat_map(|p| p.corners_m.iter().flat_map(|c| c.iter().map(|&v| (v / lu) as f32)))
            .collect();
        prm.add("FORCE_PLATFORM", "CORNERS", Val::Floats(corners, vec![3, 4, np]));
        let origin: Vec<f32> = cap
            .plates
            .iter()
            .flat_map(|p| p.origin_m.iter().map(|&v| (v / lu) as f32))
            .collect();
        prm.add("FORCE_PLATFORM", "ORIGIN", Val::Floats(origin, vec![3, np]));
        let nmax = cap.plates.iter().map(|p| p.channels.len()).max().unwrap_or(0);
        if nmax > 255 {
            return Err(err("plates", "more than 255 channels in a plate".into()));
        }
        let mut chan = Vec::new();
        for p in &cap.plates {
            for k in 0..nmax {
                chan.push(p.channels.get(k).map_or(0, |&c| (c + 1) as u16 as i16));
            }
        }
        prm.add("FORCE_PLATFORM", "CHANNEL", Val::Ints(chan, vec![nmax, np]));
        let mut cal = Vec::new();
        for p in &cap.plates {
            for k in 0..6 {
                for r in 0..6 {
                    let d = if r == k { 1.0 } else { 0.0 };
                    cal.push(p.cal_matrix.get(r).and_then(|row| row.get(k)).copied().unwrap_or(d) as f32);
                }
            }
        }
        prm.add("FORCE_PLATFORM", "CAL_MATRIX", Val::Floats(cal, vec![6, 6, np]));
    }
    // EVENT
    if !cap.events.is_empty() {
        let ev = &cap.events;
        if ev.len() > 255 {
            return Err(err("events", format!("{} events (255 at most)", ev.len())));
        }
        prm.ints_1d("EVENT", "USED", &[ev.len() as i16]);
        prm.strings(
            "EVENT",
            "LABELS",
            &ev.iter().map(|e| e.label.clone()).collect::<Vec<_>>(),
        );
        prm.strings(
            "EVENT",
            "CONTEXTS",
            &ev.iter().map(|e| e.context.clone()).collect::<Vec<_>>(),
        );
        prm.strings("EVENT", "DESCRIPTIONS", &vec![String::new(); ev.len()]);
        let times: Vec<f32> = ev
            .iter()
            .flat_map(|e| {
                let m = (e.time_s / 60.0).floor();
                [m as f32, (e.time_s - 60.0 * m) as f32]
            })
            .collect();
        prm.add("EVENT", "TIMES", Val::Floats(times, vec![2, ev.len()]));
    }
    if long {
        let split = |v: usize| vec![(v & 0xffff) as u16 as i16, ((v >> 16) & 0xffff) as u16 as i16];
        prm.add("TRIAL", "ACTUAL_START_FIELD", Val::Ints(split(first_frame), vec![2]));
        prm.add("TRIAL", "ACTUAL_END_FIELD", Val::Ints(split(last_frame), vec![2]));
    }
    prm.strings("MANUFACTURER", "SOFTWARE", &["gaitlab-mocap".to_string()]);

    // layout: header (block 1), parameters (block 2…), data
    let pbytes_len = prm.encode().len() + 4;
    let n_pblocks = pbytes_len.div_ceil(512);
    if n_pblocks > 255 {
        return Err(err(
            "parameters",
            format!("parameter section needs {n_pblocks} blocks (255 at most)"),
        ));
    }
    let data_start = 2 + n_pblocks;
    if data_start > 32767 {
        return Err(err("parameters", "data start block too large".into()));
    }
    if let Some(g) = prm.groups.iter_mut().find(|g| g.0 == "POINT") {
        if let Some(p) = g.1.iter_mut().find(|p| p.0 == "DATA_START") {
            p.1 = Val::Ints(vec![data_start as i16], vec![1]);
        }
    }
    let mut out = vec![0u8; 512];
    let put16 = |o: &mut Vec<u8>, word: usize, v: u16| o[2 * (word - 1)..2 * word].copy_from_slice(&v.to_le_bytes());
    let putf = |o: &mut Vec<u8>, word: usize, v: f32| o[2 * (word - 1)..2 * word + 2].copy_from_slice(&v.to_le_bytes());
    out[0] = 2;
    out[1] = 0x50;
    put16(&mut out, 2, n_points as u16);
    put16(&mut out, 3, (n_ch * spf) as u16);
    put16(&mut out, 4, if long { 1 } else { first_frame as u16 });
    put16(&mut out, 5, if long { 0xFFFF } else { last_frame as u16 });
    put16(&mut out, 6, 0);
    putf(&mut out, 7, -1.0);
    put16(&mut out, 9, data_start as u16);
    put16(&mut out, 10, spf as u16);
    putf(&mut out, 11, point_rate as f32);
    put16(&mut out, 150, 12345);
    let mut psec = vec![1u8, 0x50, n_pblocks as u8, 84];
    psec.extend(prm.encode());
    psec.resize(n_pblocks * 512, 0);
    out.extend(psec);
    out.reserve(n_frames * (16 * n_points + 4 * n_ch * spf));
    for f in 0..n_frames {
        for m in 0..n_points {
            let p = mk.xyz_m[f * n_points + m];
            if p.iter().all(|v| v.is_finite()) {
                for v in p {
                    out.extend(((v / lu) as f32).to_le_bytes());
                }
                out.extend(0f32.to_le_bytes());
            } else {
                for _ in 0..3 {
                    out.extend(0f32.to_le_bytes());
                }
                out.extend((-1f32).to_le_bytes());
            }
        }
        for s in f * spf..(f + 1) * spf {
            for c in &an.samples {
                out.extend((c[s] as f32).to_le_bytes());
            }
        }
    }
    let padded = out.len().div_ceil(512) * 512;
    out.resize(padded, 0);
    Ok(out)
}
