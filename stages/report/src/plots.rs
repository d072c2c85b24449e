//! SVG figures drawn with plotters' SVG backend.
//!
//! Text: plotters is built without a font backend (no `ttf`, no `ab_glyph`), so it only
//! estimates text extents and writes `<text font-family="sans-serif">` elements; the browser
//! (or PDF printer) renders them with its own fonts. No system font is read at build or run
//! time and no font is embedded or fetched.

use plotters::prelude::*;

pub type Rgb = (u8, u8, u8);

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

const FONT: &str = "sans-serif";
const GRID_LIGHT: RGBColor = RGBColor(238, 240, 243);
const GRID_BOLD: RGBColor = RGBColor(214, 218, 224);
const AXIS: RGBColor = RGBColor(90, 96, 105);

fn clean(svg: String) -> String {
    // plotters writes a bare <svg> element; keep it as is but make sure no XML prolog slips in
    match svg.find("<svg") {
        Some(i) => svg[i..].to_string(),
        None => svg,
    }
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("plot error: {e:?}")
}

/// One condition's curve in a panel.
pub struct Series<'a> {
    pub color: Rgb,
    pub dashed: bool,
    pub mean: &'a [f64],
    pub sd: &'a [f64],
    pub cycles: Option<&'a [Vec<f64>]>,
    /// Mean foot off (% cycle): a short tick on the x axis.
    pub foot_off_pct: Option<f64>,
}

fn finite_range(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

fn pad(lo: f64, hi: f64) -> (f64, f64) {
    let span = (hi - lo).max(1e-6);
    let p = 0.08 * span;
    if hi - lo < 1e-6 {
        (lo - 1.0, hi + 1.0)
    } else {
        (lo - p, hi + p)
    }
}

fn pct_axis(n: usize) -> impl Iterator<Item = f64> + Clone {
    (0..n).map(move |i| 100.0 * i as f64 / (n - 1).max(1) as f64)
}

/// A time-normalised panel: mean ± SD band per condition, optional normative band in grey.
pub fn curve_panel(
    title: &str,
    unit: &str,
    series: &[Series],
    norm: Option<(&[f64], &[f64])>,
    size: (u32, u32),
) -> Result<String, String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut all: Vec<f64> = Vec::new();
        for s in series {
            for (m, d) in s.mean.iter().zip(s.sd) {
                let d = if d.is_finite() { *d } else { 0.0 };
                all.push(m + d);
                all.push(m - d);
            }
            if let Some(c) = s.cycles {
                all.extend(c.iter().flatten());
            }
        }
        if let Some((m, d)) = norm {
            for (a, b) in m.iter().zip(d) {
                all.push(a + b);
                all.push(a - b);
            }
        }
        let (lo, hi) = finite_range(all.into_iter()).unwrap_or((-1.0, 1.0));
        let (lo, hi) = pad(lo, hi);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 15).into_font().color(&RGBColor(30, 36, 44)))
            .margin_left(6)
            .margin_right(12)
            .margin_top(4)
            .margin_bottom(4)
            .x_label_area_size(34)
            .y_label_area_size(48)
            .build_cartesian_2d(0f64..100f64, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_labels(6)
            .y_labels(6)
            .x_desc("% gait cycle")
            .y_desc(unit)
            .label_style((FONT, 11).into_font().color(&AXIS))
            .axis_desc_style((FONT, 11).into_font().color(&AXIS))
            .light_line_style(GRID_LIGHT)
            .bold_line_style(GRID_BOLD)
            .axis_style(AXIS)
            .y_label_formatter(&|v| fmt_tick(*v))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(err)?;
        if lo < 0.0 && hi > 0.0 {
            chart
                .draw_series(LineSeries::new(
                    [(0.0, 0.0), (100.0, 0.0)],
                    RGBColor(150, 155, 162).stroke_width(1),
                ))
                .map_err(err)?;
        }
        if let Some((m, d)) = norm {
            let xs: Vec<f64> = pct_axis(m.len()).collect();
            let mut pts: Vec<(f64, f64)> = xs.iter().zip(m.iter().zip(d)).map(|(x, (a, b))| (*x, a + b)).collect();
            pts.extend(xs.iter().zip(m.iter().zip(d)).rev().map(|(x, (a, b))| (*x, a - b)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    pts,
                    RGBColor(170, 174, 180).mix(0.35).filled(),
                )))
                .map_err(err)?;
        }
        for s in series {
            let c = rgb(s.color);
            if let Some(cy) = s.cycles {
                for v in cy {
                    chart
                        .draw_series(LineSeries::new(
                            pct_axis(v.len()).zip(v.iter().copied()),
                            c.mix(0.35).stroke_width(1),
                        ))
                        .map_err(err)?;
                }
            }
            let ok = s.mean.iter().all(|v| v.is_finite());
            if !ok {
                continue;
            }
            if s.sd.iter().all(|v| v.is_finite()) && s.sd.iter().any(|v| *v > 0.0) {
                let xs: Vec<f64> = pct_axis(s.mean.len()).collect();
                let mut pts: Vec<(f64, f64)> = xs
                    .iter()
                    .zip(s.mean.iter().zip(s.sd))
                    .map(|(x, (a, b))| (*x, a + b))
                    .collect();
                pts.extend(
                    xs.iter()
                        .zip(s.mean.iter().zip(s.sd))
                        .rev()
                        .map(|(x, (a, b))| (*x, a - b)),
                );
                chart
                    .draw_series(std::iter::once(Polygon::new(pts, c.mix(0.16).filled())))
                    .map_err(err)?;
            }
            let pts: Vec<(f64, f64)> = pct_axis(s.mean.len()).zip(s.mean.iter().copied()).collect();
            if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, c.stroke_width(2)))
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                    .map_err(err)?;
            }
            if let Some(fo) = s.foot_off_pct.filter(|v| v.is_finite()) {
                let h = hi - lo;
                chart
                    .draw_series(LineSeries::new([(fo, lo), (fo, lo + 0.07 * h)], c.stroke_width(2)))
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(clean(buf))
}

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a >= 100.0 || a == 0.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// Horizontal grouped bars: one row per category, one bar per group (condition or side).
pub fn bar_chart(
    title: &str,
    x_desc: &str,
    categories: &[String],
    groups: &[(String, Rgb, Vec<f64>)],
    width: u32,
) -> Result<String, String> {
    let n = categories.len().max(1);
    let ng = groups.len().max(1);
    let row_h = (10 + 12 * ng) as u32;
    let height = 70 + row_h * n as u32;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let vals = groups.iter().flat_map(|g| g.2.iter().copied());
        let (lo, hi) = finite_range(vals).unwrap_or((-1.0, 1.0));
        let (lo, hi) = (lo.min(0.0), hi.max(0.0));
        let (lo, hi) = pad(lo, hi);
        let label_w = categories.iter().map(|c| c.chars().count()).max().unwrap_or(4) as u32 * 7 + 16;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 15).into_font().color(&RGBColor(30, 36, 44)))
            .margin_right(16)
            .margin_left(4)
            .x_label_area_size(36)
            .y_label_area_size(label_w.min(width / 2))
            .build_cartesian_2d(lo..hi, 0f64..n as f64)
            .map_err(err)?;
        let cats = categories.to_vec();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .set_tick_mark_size(LabelAreaPosition::Left, 0)
            .x_labels(8)
            .y_labels(n * 2 + 1)
            .x_desc(x_desc)
            .label_style((FONT, 11).into_font().color(&AXIS))
            .axis_desc_style((FONT, 11).into_font().color(&AXIS))
            .light_line_style(GRID_LIGHT)
            .bold_line_style(GRID_BOLD)
            .axis_style(AXIS)
            .x_label_formatter(&|v| fmt_tick(*v))
            .y_label_formatter(&move |v| {
                // labels at row centres (n − i − 0.5), rows top to bottom
                let k = n as f64 - v - 0.5;
                let i = k.round();
                if (k - i).abs() < 0.05 && i >= 0.0 && (i as usize) < cats.len() {
                    cats[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new([(0.0, 0.0), (0.0, n as f64)], AXIS.stroke_width(1)))
            .map_err(err)?;
        let bh = 0.8 / ng as f64;
        for (gi, (_, color, v)) in groups.iter().enumerate() {
            let c = rgb(*color);
            for (i, x) in v.iter().enumerate() {
                if !x.is_finite() {
                    continue;
                }
                let top = n as f64 - i as f64 - 0.1 - gi as f64 * bh;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(0.0, top), (*x, top - bh * 0.9)],
                        c.filled(),
                    )))
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(clean(buf))
}

/// One foot placement: heel point, toe point (optional), side colour.
pub struct Mark {
    pub heel: (f64, f64),
    pub toe: Option<(f64, f64)>,
    pub crutch: bool,
    pub color: Rgb,
}

/// Transverse-plane placements: forward on x, lateral (left up) on y, equal scales.
pub fn placement_plot(title: &str, marks: &[Mark], width: u32) -> Result<String, String> {
    let xs = marks
        .iter()
        .flat_map(|m| std::iter::once(m.heel.0).chain(m.toe.map(|t| t.0)));
    let ys = marks
        .iter()
        .flat_map(|m| std::iter::once(m.heel.1).chain(m.toe.map(|t| t.1)));
    let (x0, x1) = finite_range(xs).unwrap_or((0.0, 1.0));
    let (y0, y1) = finite_range(ys).unwrap_or((-0.3, 0.3));
    let (x0, x1) = (x0 - 0.1, x1 + 0.1);
    let yc = 0.5 * (y0 + y1);
    let yh = (0.5 * (y1 - y0) + 0.1).max(0.3);
    let (y0, y1) = (yc - yh, yc + yh);
    let plot_w = width as f64 - 70.0;
    let height = ((plot_w * (y1 - y0) / (x1 - x0)) + 80.0).clamp(160.0, 420.0) as u32;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 15).into_font().color(&RGBColor(30, 36, 44)))
            .margin_right(14)
            .x_label_area_size(34)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("forward (m)")
            .y_desc("lateral, left + (m)")
            .label_style((FONT, 11).into_font().color(&AXIS))
            .axis_desc_style((FONT, 11).into_font().color(&AXIS))
            .light_line_style(GRID_LIGHT)
            .bold_line_style(GRID_BOLD)
            .axis_style(AXIS)
            .x_label_formatter(&|v| format!("{v:.1}"))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .draw()
            .map_err(err)?;
        for m in marks {
            let c = rgb(m.color);
            if m.crutch {
                chart
                    .draw_series(std::iter::once(Circle::new(m.heel, 5, c.stroke_width(2))))
                    .map_err(err)?;
            } else {
                if let Some(t) = m.toe {
                    chart
                        .draw_series(LineSeries::new([m.heel, t], c.stroke_width(5)))
                        .map_err(err)?;
                }
                chart
                    .draw_series(std::iter::once(Circle::new(m.heel, 4, c.filled())))
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(clean(buf))
}
