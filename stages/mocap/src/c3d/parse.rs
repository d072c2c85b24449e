//! Byte-level decoding of C3D files: header, parameter section, data section.
//! Every read is bounds-checked; nothing here can panic on malformed input.

use super::{C3dError, ErrorKind, Group, Header, HeaderEvent, ParamData, Parameter, Processor};

/// Byte cursor over the whole file with processor-aware number decoding.
pub(crate) struct Bytes<'a> {
    pub b: &'a [u8],
    pub name: &'a str,
}

impl<'a> Bytes<'a> {
    pub fn err(&self, kind: ErrorKind, at: impl Into<String>, msg: impl Into<String>) -> C3dError {
        C3dError {
            file: self.name.to_string(),
            kind,
            at: at.into(),
            message: msg.into(),
        }
    }
    pub fn get(&self, off: usize, n: usize, what: &str) -> Result<&'a [u8], C3dError> {
        off.checked_add(n).and_then(|end| self.b.get(off..end)).ok_or_else(|| {
            self.err(
                ErrorKind::Truncated,
                format!("byte {off}"),
                format!("file ends ({} bytes) while reading {what} ({n} bytes)", self.b.len()),
            )
        })
    }
    pub fn u8(&self, off: usize, what: &str) -> Result<u8, C3dError> {
        Ok(self.get(off, 1, what)?[0])
    }
    pub fn u16(&self, p: Processor, off: usize, what: &str) -> Result<u16, C3dError> {
        let s = self.get(off, 2, what)?;
        Ok(dec_u16(p, [s[0], s[1]]))
    }
    pub fn f32(&self, p: Processor, off: usize, what: &str) -> Result<f32, C3dError> {
        let s = self.get(off, 4, what)?;
        Ok(dec_f32(p, [s[0], s[1], s[2], s[3]]))
    }
}

pub(crate) fn dec_u16(p: Processor, s: [u8; 2]) -> u16 {
    match p {
        Processor::Mips => u16::from_be_bytes(s),
        _ => u16::from_le_bytes(s),
    }
}

pub(crate) fn dec_i16(p: Processor, s: [u8; 2]) -> i16 {
    dec_u16(p, s) as i16
}

/// Intel: IEEE little-endian. MIPS: IEEE big-endian. DEC (VAX F-float): the two 16-bit words
/// are swapped relative to IEEE and the exponent is biased by 2 more (value = IEEE bits / 4);
/// a zero exponent means 0.
pub(crate) fn dec_f32(p: Processor, s: [u8; 4]) -> f32 {
    match p {
        Processor::Intel => f32::from_le_bytes(s),
        Processor::Mips => f32::from_be_bytes(s),
        Processor::Dec => {
            let bits =
                (u32::from(u16::from_le_bytes([s[0], s[1]])) << 16) | u32::from(u16::from_le_bytes([s[2], s[3]]));
            if (bits >> 23) & 0xff == 0 {
                0.0
            } else {
                f32::from_bits(bits) * 0.25
            }
        }
    }
}

/// True when the 4-byte word has its sign bit set, whatever the processor (used for the
/// "residual < 0 means invalid point" rule on float data).
pub(crate) fn f32_sign_negative(p: Processor, s: [u8; 4]) -> bool {
    match p {
        Processor::Intel => s[3] & 0x80 != 0,
        Processor::Dec => s[1] & 0x80 != 0,
        Processor::Mips => s[0] & 0x80 != 0,
    }
}

pub(crate) fn processor_from_byte(v: u8) -> Option<Processor> {
    match v {
        84 => Some(Processor::Intel),
        85 => Some(Processor::Dec),
        86 => Some(Processor::Mips),
        _ => None,
    }
}

/// Header (block 1). The processor type comes from the parameter-section header.
pub(crate) fn read_header(b: &Bytes, p: Processor) -> Result<Header, C3dError> {
    let w = |word: usize, what: &str| b.u16(p, 2 * (word - 1), what);
    let f = |word: usize, what: &str| b.f32(p, 2 * (word - 1), what);
    let mut events = Vec::new();
    let n_events = w(151, "header event count")?;
    let four_char = w(150, "header event label flag")? == 12345;
    for i in 0..18usize.min(n_events as usize) {
        let time = f(153 + 2 * i, "header event time")?;
        let display = b.u8(376 + i, "header event display flag")?;
        let lab = b.get(396 + 4 * i, if four_char { 4 } else { 2 }, "header event label")?;
        events.push(HeaderEvent {
            label: trim_bytes(lab),
            time_s: f64::from(time),
            display: display != 0,
        });
    }
    Ok(Header {
        param_block: b.u8(0, "header parameter block")?,
        n_points: w(2, "header point count")?,
        n_analog_total: w(3, "header analog count")?,
        first_frame: w(4, "header first frame")?,
        last_frame: w(5, "header last frame")?,
        max_gap: w(6, "header max gap")?,
        scale: f(7, "header scale factor")?,
        data_start: w(9, "header data start")?,
        analog_per_frame: w(10, "header analog samples per frame")?,
        frame_rate: f(11, "header frame rate")?,
        label_range_block: if w(148, "header label/range flag")? == 12345 {
            w(149, "header label block")?
        } else {
            0
        },
        events,
    })
}

/// The dimensions of a parameter, zero ones left out, must not declare more bytes than the
/// file has: the data of a real parameter is in the file, and a zero-width string array still
/// makes one (empty) string per column ([`super::Parameter::strings`]).
fn check_dims(b: &Bytes, pos: usize, name: &str, dims: &[usize], elem: usize) -> Result<(), C3dError> {
    let declared = dims.iter().filter(|&&d| d > 0).try_fold(elem, |n, &d| n.checked_mul(d));
    match declared {
        Some(n) if n <= b.b.len() => Ok(()),
        _ => Err(b.err(
            ErrorKind::CorruptParameters,
            format!("parameter section, byte {pos}"),
            format!(
                "parameter {name}: dimensions {dims:?} declare more data than the file's {} bytes",
                b.b.len()
            ),
        )),
    }
}

pub(crate) fn trim_bytes(s: &[u8]) -> String {
    let end = s.iter().position(|&c| c == 0).unwrap_or(s.len());
    String::from_utf8_lossy(&s[..end]).trim().to_string()
}

fn valid_name(s: &[u8]) -> bool {
    !s.is_empty() && s.iter().all(|&c| (0x20..0x7f).contains(&c)) && s.iter().any(|&c| c != b' ')
}

/// Parameter section starting at byte `start` (its 4-byte header included).
/// Items are followed through their "next" pointers. A pointer that goes backwards, lands
/// inside the item just read, or leaves the file, and a name with non-printable characters, are
/// reported as a corrupt parameter section.
pub(crate) fn read_parameters(b: &Bytes, start: usize, p: Processor) -> Result<Vec<Group>, C3dError> {
    let n_blocks = b.u8(start + 2, "parameter section header")? as usize;
    let corrupt = |at: usize, msg: String| {
        b.err(
            ErrorKind::CorruptParameters,
            format!("parameter section, byte {at}"),
            msg,
        )
    };
    let mut groups: Vec<Group> = Vec::new();
    let mut params: Vec<(i8, Parameter)> = Vec::new();
    let mut pos = start + 4;
    let _ = n_blocks; // the block count is not trusted: pointers decide
    loop {
        if pos >= b.b.len() {
            // a section that runs to the end of a file with no data is tolerated
            break;
        }
        let n_raw = b.u8(pos, "parameter name length")? as i8;
        if n_raw == 0 {
            break;
        }
        let id = b.u8(pos + 1, "parameter group id")? as i8;
        if id == 0 {
            return Err(corrupt(pos, "item with group id 0".into()));
        }
        let n = n_raw.unsigned_abs() as usize;
        let name_b = b.get(pos + 2, n, "parameter name")?;
        if !valid_name(name_b) {
            return Err(corrupt(
                pos,
                format!(
                    "item name {:?} has non-printable characters",
                    String::from_utf8_lossy(name_b)
                ),
            ));
        }
        let name = String::from_utf8_lossy(name_b).trim().to_uppercase();
        let off_pos = pos + 2 + n;
        let next_rel = b.u16(p, off_pos, "parameter next-item offset")? as i16;
        let next = if next_rel == 0 {
            None
        } else {
            Some(off_pos as i64 + i64::from(next_rel))
        };
        let mut q = off_pos + 2;
        let item_what = |q: usize| format!("parameter {name} at byte {q}");
        if id < 0 {
            let dl = b.u8(q, &item_what(q))? as usize;
            let desc = b.get(q + 1, dl, &item_what(q)).map(trim_bytes).unwrap_or_default();
            q += 1 + dl;
            let gid = id;
            if let Some(g) = groups.iter_mut().find(|g| g.id == gid) {
                g.name = name;
                g.description = desc;
                g.locked = n_raw < 0;
            } else {
                groups.push(Group {
                    id: gid,
                    name,
                    description: desc,
                    locked: n_raw < 0,
                    params: Vec::new(),
                });
            }
        } else {
            let t = b.u8(q, &item_what(q))? as i8;
            let nd = b.u8(q + 1, &item_what(q))? as usize;
            let dims: Vec<usize> = b.get(q + 2, nd, &item_what(q))?.iter().map(|&d| d as usize).collect();
            q += 2 + nd;
            let elem = match t {
                -1 | 1 => 1,
                2 => 2,
                4 => 4,
                _ => return Err(corrupt(pos, format!("parameter {name}: unknown data type {t}"))),
            };
            check_dims(b, pos, &name, &dims, elem)?;
            let count: usize = dims.iter().product::<usize>().max(if nd == 0 { 1 } else { 0 });
            let raw = b.get(q, count * elem, &item_what(q)).map_err(|_| {
                b.err(
                    ErrorKind::Truncated,
                    format!("parameter section, byte {pos}"),
                    format!(
                        "parameter {name}: data ({} bytes, dimensions {dims:?}) runs past the end of the file",
                        count * elem
                    ),
                )
            })?;
            q += count * elem;
            let data = match t {
                -1 => ParamData::Char(raw.to_vec()),
                1 => ParamData::Byte(raw.iter().map(|&v| v as i8).collect()),
                2 => ParamData::Int(raw.chunks_exact(2).map(|c| dec_i16(p, [c[0], c[1]])).collect()),
                _ => ParamData::Float(
                    raw.chunks_exact(4)
                        .map(|c| dec_f32(p, [c[0], c[1], c[2], c[3]]))
                        .collect(),
                ),
            };
            // description: tolerated when missing or cut by the next pointer
            let mut desc = String::new();
            if let Ok(dl) = b.u8(q, "parameter description length") {
                let dl = dl as usize;
                if next.is_none_or(|nx| (q + 1 + dl) as i64 <= nx) {
                    desc = b
                        .get(q + 1, dl, "parameter description")
                        .map(trim_bytes)
                        .unwrap_or_default();
                    q += 1 + dl;
                }
            }
            params.push((
                id,
                Parameter {
                    name,
                    description: desc,
                    locked: n_raw < 0,
                    dims,
                    data,
                },
            ));
        }
        match next {
            None => break,
            Some(nx) => {
                // the pointer must not land inside what was just read (a missing description byte
                // is tolerated) and must stay inside the file
                if nx < q as i64 - 1 || nx <= pos as i64 {
                    return Err(corrupt(
                        pos,
                        format!("next-item offset {next_rel} points back into the item (to byte {nx})"),
                    ));
                }
                if nx as usize > b.b.len() {
                    return Err(corrupt(
                        pos,
                        format!("next-item offset {next_rel} points past the end of the file (byte {nx})"),
                    ));
                }
                pos = nx as usize;
            }
        }
    }
    attach_params(&mut groups, params);
    Ok(groups)
}

/// Put each parameter in its group (one made, unnamed, for an id without a group item); a
/// repeated parameter replaces the earlier one (as ezc3d does). Linear time: a file of 10^5
/// parameters in one group must not take 10^10 comparisons.
fn attach_params(groups: &mut Vec<Group>, params: Vec<(i8, Parameter)>) {
    let mut slot: std::collections::HashMap<(i8, String), usize> = std::collections::HashMap::new();
    for (id, prm) in params {
        let gid = -id;
        let gi = match groups.iter().position(|g| g.id == gid) {
            Some(i) => i,
            None => {
                groups.push(Group {
                    id: gid,
                    name: String::new(),
                    description: String::new(),
                    locked: false,
                    params: Vec::new(),
                });
                groups.len() - 1
            }
        };
        let g = &mut groups[gi];
        match slot.get(&(gid, prm.name.clone())) {
            Some(&k) => g.params[k] = prm,
            None => {
                slot.insert((gid, prm.name.clone()), g.params.len());
                g.params.push(prm);
            }
        }
    }
}
