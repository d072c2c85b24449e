//! Text of the report: HTML escaping, colours, numbers with the unit's decimals.

use crate::params::Stat;
use crate::plots::Rgb;

/// Escape text for HTML element content and attribute values.
pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// CSS hex colour `#rrggbb`.
pub(super) fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// Decimals shown for a unit.
pub(super) fn decimals(unit: &str) -> usize {
    match unit {
        "s" | "m" => 3,
        "m/s" | "%BW·H" => 2,
        _ => 1,
    }
}

/// Fixed decimals, with a rounded −0 printed as 0.
pub(super) fn fmt(v: f64, unit: &str) -> String {
    signed(v, decimals(unit), false)
}

/// `d` decimals, `–` when not finite, a rounded −0 as 0, and with `plus` a `+` before positive
/// values.
pub(super) fn signed(v: f64, d: usize, plus: bool) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let s = format!("{:.*}", d, v);
    let zero = s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.');
    if zero {
        format!("{:.*}", d, 0.0)
    } else if plus && v > 0.0 {
        format!("+{s}")
    } else {
        s
    }
}

/// `mean ± SD`, or the mean alone when there is no SD (one cycle).
pub(super) fn fmt_sd(s: &Stat, unit: &str) -> String {
    if !s.mean.is_finite() {
        return "–".into();
    }
    if s.sd.is_finite() && s.n > 1 {
        format!("{} ± {}", fmt(s.mean, unit), fmt(s.sd, unit))
    } else {
        fmt(s.mean, unit)
    }
}
