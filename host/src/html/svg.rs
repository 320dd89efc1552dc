//! Hand-written inline SVG charts for the report page: grouped bars with ±σ whiskers, box
//! plots on a logarithmic axis, and error-vector views of the cell. Every string that reaches
//! the output goes through [`escape`]; numbers in `data-*` attributes are written in Rust's
//! shortest round-trip form so a script reads back exactly the JSON report's values.

use std::fmt::Write;

use crate::identification::ErrorStats;

/// Colours of the series (before, after, third), colour-blind safe (ColorBrewer Dark2).
pub const SERIES_COLOURS: [&str; 3] = ["#d95f02", "#1b9e77", "#7570b3"];

/// Estimated width of one character of a group label (px, 13 px sans-serif).
const LABEL_CHAR_WIDTH: f64 = 7.2;

/// Colours of regions in the vector views.
const REGION_COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
];

/// The colour of region number `i`.
pub fn region_colour(i: usize) -> &'static str {
    REGION_COLOURS[i % REGION_COLOURS.len()]
}

/// Escapes text for HTML/XML text and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            // Control characters are not allowed in XML 1.0; a user file should not carry them.
            c if c.is_control() && c != '\n' && c != '\t' => out.push('\u{fffd}'),
            c => out.push(c),
        }
    }
    out
}

/// A step of 1, 2 or 5 × 10^k near `range / target` (for axis ticks).
pub fn nice_step(range: f64, target: f64) -> f64 {
    if !(range.is_finite() && range > 0.0) {
        return 1.0;
    }
    let raw = range / target;
    let magnitude = 10f64.powf(raw.log10().floor());
    let f = raw / magnitude;
    let nice = if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * magnitude
}

/// The largest 1, 2 or 5 × 10^k not above `v` (for arrow scales).
pub fn nice_floor(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let magnitude = 10f64.powf(v.log10().floor());
    let f = v / magnitude;
    let nice = if f >= 5.0 {
        5.0
    } else if f >= 2.0 {
        2.0
    } else {
        1.0
    };
    nice * magnitude
}

/// A tick label: as few decimals as the step needs.
fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    // Snap to zero so rounding noise never prints "-0".
    let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// One group of bars (a region) with one statistic per series.
#[derive(Debug, Clone)]
pub struct BarGroup {
    /// Group name (a region), shown under the bars.
    pub name: String,
    /// One value per series; `None` draws no bar.
    pub values: Vec<Option<ErrorStats>>,
}

/// Grouped bar chart of mean ± σ (mm) in the style of the paper's Fig. 10. Each group is a
/// `<g class="bar-group" data-group=…>`, each bar a `<g class="bar" data-series=…
/// data-mean=… data-std-dev=… data-n=…>`.
pub fn bar_chart(title: &str, series: &[&str], groups: &[BarGroup]) -> String {
    let (width, mut height) = (540.0, 360.0);
    let (left, right, top, mut bottom) = (56.0, 10.0, 40.0, 36.0);
    let plot_w = width - left - right;
    // Group names wider than their slot are slanted; the chart grows to hold them.
    let group_w = plot_w / groups.len().max(1) as f64;
    let longest = groups
        .iter()
        .map(|g| g.name.chars().count())
        .max()
        .unwrap_or(0) as f64;
    let slant = longest * LABEL_CHAR_WIDTH > group_w - 4.0;
    if slant {
        let extra = longest * LABEL_CHAR_WIDTH * 0.5;
        height += extra;
        bottom += extra;
    }
    let plot_h = height - top - bottom;
    let max = groups
        .iter()
        .flat_map(|g| g.values.iter().flatten())
        .map(|s| s.mean + s.std_dev)
        .fold(0.0, f64::max);
    let step = nice_step(max.max(1e-3), 5.0);
    // Headroom above the tallest whisker for its value label.
    let y_max = (max * 1.15 / step).ceil().max(1.0) * step;
    let y = |v: f64| top + plot_h * (1.0 - v / y_max);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg class="chart" role="img" viewBox="0 0 {width} {height}" width="{width}" height="{height}"><title>{t}</title>"#,
        t = escape(title)
    );
    // Grid and y axis.
    let mut v = 0.0;
    while v <= y_max + step * 1e-6 {
        let yy = y(v);
        let _ = write!(
            s,
            r##"<line x1="{left}" x2="{x2}" y1="{yy:.1}" y2="{yy:.1}" stroke="#ddd"/><text x="{tx}" y="{ty:.1}" text-anchor="end" class="tick">{label}</text>"##,
            x2 = left + plot_w,
            tx = left - 6.0,
            ty = yy + 4.0,
            label = tick_label(v, step)
        );
        v += step;
    }
    let _ = write!(
        s,
        r#"<text x="16" y="{cy}" transform="rotate(-90 16 {cy})" text-anchor="middle" class="axis">mean error Ē ± σ (mm)</text>"#,
        cy = top + plot_h / 2.0
    );
    legend(&mut s, left, series, "");
    let bar_w = (group_w * 0.8 / series.len().max(1) as f64).min(60.0);
    for (gi, g) in groups.iter().enumerate() {
        let gx = left + group_w * gi as f64;
        let bars_x = gx + (group_w - bar_w * series.len() as f64) / 2.0;
        let _ = write!(
            s,
            r#"<g class="bar-group" data-group="{}">"#,
            escape(&g.name)
        );
        for (k, value) in g.values.iter().enumerate() {
            let Some(st) = value else { continue };
            let x = bars_x + bar_w * k as f64;
            let (y0, y1) = (y(st.mean), y(0.0));
            let (ya, yb) = (y(st.mean + st.std_dev), y((st.mean - st.std_dev).max(0.0)));
            let cx = x + bar_w / 2.0;
            let label_y = ya.min(y0) - 5.0;
            // A label wider than its bar is turned upright so neighbours do not overlap.
            let label_pos = if bar_w < 36.0 {
                format!(
                    r#"text-anchor="start" transform="rotate(-90 {:.1} {:.1})" dx="0" dy="4""#,
                    cx, label_y
                )
            } else {
                r#"text-anchor="middle""#.to_string()
            };
            let _ = write!(
                s,
                r##"<g class="bar" data-series="{series}" data-mean="{mean}" data-std-dev="{sd}" data-n="{n}"><title>{series}: {mean:.3} ± {sd:.3} mm (n = {n})</title><rect x="{x:.1}" y="{y0:.1}" width="{w:.1}" height="{h:.1}" fill="{c}"/><line x1="{cx:.1}" x2="{cx:.1}" y1="{ya:.1}" y2="{yb:.1}" stroke="#222" stroke-width="1.5"/><line x1="{l:.1}" x2="{r:.1}" y1="{ya:.1}" y2="{ya:.1}" stroke="#222" stroke-width="1.5"/><line x1="{l:.1}" x2="{r:.1}" y1="{yb:.1}" y2="{yb:.1}" stroke="#222" stroke-width="1.5"/><text x="{cx:.1}" y="{label_y:.1}" {label_pos} class="value">{mean:.3}</text></g>"##,
                series = escape(series.get(k).copied().unwrap_or("")),
                mean = st.mean,
                sd = st.std_dev,
                n = st.n,
                w = bar_w - 2.0,
                h = (y1 - y0).max(0.5),
                c = SERIES_COLOURS[k % SERIES_COLOURS.len()],
                l = cx - bar_w / 5.0,
                r = cx + bar_w / 5.0,
                label_pos = label_pos,
            );
        }
        let (x, ty) = (gx + group_w / 2.0, top + plot_h + 18.0);
        let place = if slant {
            format!(r#"text-anchor="end" transform="rotate(-30 {x:.1} {ty:.1})""#)
        } else {
            r#"text-anchor="middle""#.to_string()
        };
        let _ = write!(
            s,
            r#"<text x="{x:.1}" y="{ty:.1}" {place} class="group">{name}</text></g>"#,
            name = escape(&g.name)
        );
    }
    let _ = write!(
        s,
        r##"<line x1="{left}" x2="{x2}" y1="{yb}" y2="{yb}" stroke="#222"/><line x1="{left}" x2="{left}" y1="{top}" y2="{yb}" stroke="#222"/></svg>"##,
        x2 = left + plot_w,
        yb = top + plot_h
    );
    s
}

/// Quartile `q` (0–1) of sorted values, by linear interpolation.
/// A row of series swatches and names from `left`; `swatch` is extra attributes of each
/// swatch, where `{c}` stands for the series colour.
fn legend(s: &mut String, left: f64, series: &[&str], swatch: &str) {
    let mut lx = left;
    for (k, name) in series.iter().enumerate() {
        let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
        let _ = write!(
            s,
            r#"<rect x="{lx}" y="12" width="14" height="14" fill="{c}"{extra}/><text x="{tx}" y="24" class="legend">{n}</text>"#,
            extra = swatch.replace("{c}", c),
            tx = lx + 20.0,
            n = escape(name)
        );
        lx += 30.0 + 7.5 * name.chars().count() as f64;
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// One box of a box plot: a group's per-point errors for one series (mm).
#[derive(Debug, Clone)]
pub struct BoxGroup {
    /// Group name (a region).
    pub name: String,
    /// Per series, the per-point errors (mm).
    pub errors: Vec<Vec<f64>>,
}

/// Box plots of per-point errors on a log axis (mm): box = quartiles, line = median,
/// whiskers = min and max, dots = the points.
pub fn box_plot(title: &str, series: &[&str], groups: &[BoxGroup]) -> String {
    let (width, height) = (1180.0, 380.0);
    let (left, right, top, bottom) = (70.0, 16.0, 40.0, 50.0);
    let plot_w = width - left - right;
    let plot_h = height - top - bottom;
    let all: Vec<f64> = groups
        .iter()
        .flat_map(|g| g.errors.iter().flatten().copied())
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = all.iter().copied().fold(0.0, f64::max);
    let (d0, d1) = if all.is_empty() {
        (-2, 1)
    } else {
        let d0 = lo.log10().floor() as i32;
        let d1 = (hi.log10().ceil() as i32).max(d0 + 1);
        (d0, d1)
    };
    let floor = 10f64.powi(d0);
    let y = |v: f64| {
        let l = v.max(floor).log10();
        top + plot_h * (1.0 - (l - d0 as f64) / (d1 - d0) as f64)
    };
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg class="chart" role="img" viewBox="0 0 {width} {height}" width="{width}" height="{height}"><title>{t}</title>"#,
        t = escape(title)
    );
    for d in d0..=d1 {
        let v = 10f64.powi(d);
        let yy = y(v);
        let label = if d >= 0 {
            format!("{v:.0}")
        } else {
            format!("{v:.prec$}", prec = (-d) as usize)
        };
        let _ = write!(
            s,
            r##"<line x1="{left}" x2="{x2}" y1="{yy:.1}" y2="{yy:.1}" stroke="#ccc"/><text x="{tx}" y="{ty:.1}" text-anchor="end" class="tick">{label}</text>"##,
            x2 = left + plot_w,
            tx = left - 6.0,
            ty = yy + 4.0
        );
        if d < d1 {
            for m in 2..10 {
                let ym = y(v * m as f64);
                let _ = write!(
                    s,
                    r##"<line x1="{left}" x2="{x2}" y1="{ym:.1}" y2="{ym:.1}" stroke="#f0f0f0"/>"##,
                    x2 = left + plot_w
                );
            }
        }
    }
    let _ = write!(
        s,
        r#"<text x="16" y="{cy}" transform="rotate(-90 16 {cy})" text-anchor="middle" class="axis">|M − P| per point (mm, log scale)</text>"#,
        cy = top + plot_h / 2.0
    );
    legend(&mut s, left, series, r#" fill-opacity="0.35" stroke="{c}""#);
    let group_w = plot_w / groups.len().max(1) as f64;
    let box_w = (group_w * 0.7 / series.len().max(1) as f64).min(70.0);
    for (gi, g) in groups.iter().enumerate() {
        let gx = left + group_w * gi as f64;
        let x0 = gx + (group_w - box_w * series.len() as f64) / 2.0;
        let _ = write!(
            s,
            r#"<g class="box-group" data-group="{}">"#,
            escape(&g.name)
        );
        for (k, errors) in g.errors.iter().enumerate() {
            let mut sorted: Vec<f64> = errors.iter().copied().filter(|v| v.is_finite()).collect();
            if sorted.is_empty() {
                continue;
            }
            sorted.sort_by(f64::total_cmp);
            let (q1, med, q3) = (
                quantile(&sorted, 0.25),
                quantile(&sorted, 0.5),
                quantile(&sorted, 0.75),
            );
            let (min, max) = (sorted[0], sorted[sorted.len() - 1]);
            let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
            let x = x0 + box_w * k as f64 + 3.0;
            let w = box_w - 6.0;
            let cx = x + w / 2.0;
            let _ = write!(
                s,
                r##"<g class="box" data-series="{series}" data-n="{n}" data-median="{med}"><title>{series}: median {med:.3} mm, quartiles {q1:.3}–{q3:.3} mm, range {min:.3}–{max:.3} mm</title><line x1="{cx:.1}" x2="{cx:.1}" y1="{ymax:.1}" y2="{ymin:.1}" stroke="{c}"/><rect x="{x:.1}" y="{yq3:.1}" width="{w:.1}" height="{h:.1}" fill="{c}" fill-opacity="0.25" stroke="{c}"/><line x1="{x:.1}" x2="{xr:.1}" y1="{ym:.1}" y2="{ym:.1}" stroke="{c}" stroke-width="3"/>"##,
                series = escape(series.get(k).copied().unwrap_or("")),
                n = sorted.len(),
                ymax = y(max),
                ymin = y(min),
                yq3 = y(q3),
                h = (y(q1) - y(q3)).max(1.0),
                xr = x + w,
                ym = y(med),
            );
            // The points themselves, spread sideways in a fixed pattern (no randomness).
            for (i, e) in errors.iter().enumerate() {
                let dx = ((i * 7) % 11) as f64 / 10.0 - 0.5;
                let _ = write!(
                    s,
                    r##"<circle cx="{px:.1}" cy="{py:.1}" r="2.2" fill="#333" fill-opacity="0.6"/>"##,
                    px = cx + dx * w * 0.6,
                    py = y(*e)
                );
            }
            s.push_str("</g>");
        }
        let _ = write!(
            s,
            r#"<text x="{x:.1}" y="{ty}" text-anchor="middle" class="group">{name}</text></g>"#,
            x = gx + group_w / 2.0,
            ty = top + plot_h + 20.0,
            name = escape(&g.name)
        );
    }
    let _ = write!(
        s,
        r##"<line x1="{left}" x2="{left}" y1="{top}" y2="{yb}" stroke="#222"/><line x1="{left}" x2="{x2}" y1="{yb}" y2="{yb}" stroke="#222"/></svg>"##,
        yb = top + plot_h,
        x2 = left + plot_w
    );
    s
}

/// One arrow of a vector view: where it starts and the error vector (mm, measuring frame).
#[derive(Debug, Clone, Copy)]
pub struct Arrow {
    /// Region number (colour).
    pub region: usize,
    /// Measured position M (mm).
    pub at: [f64; 3],
    /// Error vector ΔP = M − P (mm).
    pub error: [f64; 3],
}

/// The plotted extent of a view: lower and upper corner (mm) in the two axes shown.
#[derive(Debug, Clone, Copy)]
pub struct Extent {
    /// Smallest coordinates (mm).
    pub min: [f64; 2],
    /// Largest coordinates (mm).
    pub max: [f64; 2],
}

impl Extent {
    /// The padded bounding box of the arrows' start points in axes `axes`.
    pub fn of(arrows: &[Arrow], axes: [usize; 2]) -> Extent {
        let mut min = [f64::INFINITY; 2];
        let mut max = [f64::NEG_INFINITY; 2];
        for a in arrows {
            for k in 0..2 {
                min[k] = min[k].min(a.at[axes[k]]);
                max[k] = max[k].max(a.at[axes[k]]);
            }
        }
        if !min[0].is_finite() {
            return Extent {
                min: [0.0, 0.0],
                max: [1.0, 1.0],
            };
        }
        let pad = 0.12 * (max[0] - min[0]).max(max[1] - min[1]).max(100.0);
        Extent {
            min: [min[0] - pad, min[1] - pad],
            max: [max[0] + pad, max[1] + pad],
        }
    }

    /// The larger side (mm).
    pub fn size(&self) -> f64 {
        (self.max[0] - self.min[0]).max(self.max[1] - self.min[1])
    }
}

/// A view of the cell along two axes (`axes`, e.g. `[0, 1]` for top x–y) with each arrow drawn
/// from its measured position along `scale` × its error vector; one mm per pixel ratio for
/// both axes. `reference_mm` is the length of the scale arrow in the corner (mm of error).
pub fn vector_view(
    title: &str,
    arrows: &[Arrow],
    axes: [usize; 2],
    extent: Extent,
    scale: f64,
    reference_mm: f64,
) -> String {
    const AXIS: [&str; 3] = ["x", "y", "z"];
    let (width, height) = (580.0, 460.0);
    let (left, right, top, bottom) = (64.0, 14.0, 30.0, 46.0);
    let plot_w = width - left - right;
    let plot_h = height - top - bottom;
    let dx = extent.max[0] - extent.min[0];
    let dy = extent.max[1] - extent.min[1];
    let px_per_mm = (plot_w / dx).min(plot_h / dy);
    // Centre the extent in the plot area.
    let ox = left + (plot_w - dx * px_per_mm) / 2.0;
    let oy = top + (plot_h - dy * px_per_mm) / 2.0;
    let sx = |v: f64| ox + (v - extent.min[0]) * px_per_mm;
    let sy = |v: f64| oy + (extent.max[1] - v) * px_per_mm;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg class="chart view" role="img" viewBox="0 0 {width} {height}" width="{width}" height="{height}"><title>{t}</title><text x="{left}" y="18" class="legend">{t}</text><rect x="{rx:.1}" y="{ry:.1}" width="{rw:.1}" height="{rh:.1}" fill="#fafafa" stroke="#888"/>"##,
        t = escape(title),
        rx = sx(extent.min[0]),
        ry = sy(extent.max[1]),
        rw = dx * px_per_mm,
        rh = dy * px_per_mm,
    );
    // Ticks on both axes.
    let step = nice_step(extent.size(), 6.0);
    let mut v = (extent.min[0] / step).ceil() * step;
    while v <= extent.max[0] {
        let x = sx(v);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" x2="{x:.1}" y1="{y0:.1}" y2="{y1:.1}" stroke="#e4e4e4"/><text x="{x:.1}" y="{ty:.1}" text-anchor="middle" class="tick">{label}</text>"##,
            y0 = sy(extent.min[1]),
            y1 = sy(extent.max[1]),
            ty = sy(extent.min[1]) + 16.0,
            label = tick_label(v, step)
        );
        v += step;
    }
    let mut v = (extent.min[1] / step).ceil() * step;
    while v <= extent.max[1] {
        let y = sy(v);
        let _ = write!(
            s,
            r##"<line x1="{x0:.1}" x2="{x1:.1}" y1="{y:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{tx:.1}" y="{ty:.1}" text-anchor="end" class="tick">{label}</text>"##,
            x0 = sx(extent.min[0]),
            x1 = sx(extent.max[0]),
            tx = sx(extent.min[0]) - 5.0,
            ty = y + 4.0,
            label = tick_label(v, step)
        );
        v += step;
    }
    let _ = write!(
        s,
        r#"<text x="{cx:.1}" y="{by}" text-anchor="middle" class="axis">{a} (mm)</text><text x="14" y="{cy:.1}" transform="rotate(-90 14 {cy:.1})" text-anchor="middle" class="axis">{b} (mm)</text>"#,
        cx = left + plot_w / 2.0,
        by = height - 8.0,
        cy = top + plot_h / 2.0,
        a = AXIS[axes[0]],
        b = AXIS[axes[1]],
    );
    let arrow = |s: &mut String, x0: f64, y0: f64, x1: f64, y1: f64, colour: &str| {
        let (ux, uy) = (x1 - x0, y1 - y0);
        let len = (ux * ux + uy * uy).sqrt();
        let _ = write!(
            s,
            r#"<circle cx="{x0:.1}" cy="{y0:.1}" r="2" fill="{colour}"/><line x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y1:.1}" stroke="{colour}" stroke-width="1.4"/>"#
        );
        if len > 3.0 {
            let (ux, uy) = (ux / len, uy / len);
            let head = 7.0_f64.min(len * 0.5);
            let (bx, by) = (x1 - ux * head, y1 - uy * head);
            let (nx, ny) = (-uy * head * 0.45, ux * head * 0.45);
            let _ = write!(
                s,
                r#"<polygon points="{x1:.1},{y1:.1} {:.1},{:.1} {:.1},{:.1}" fill="{colour}"/>"#,
                bx + nx,
                by + ny,
                bx - nx,
                by - ny
            );
        }
    };
    for a in arrows {
        let (x0, y0) = (sx(a.at[axes[0]]), sy(a.at[axes[1]]));
        let x1 = x0 + a.error[axes[0]] * scale * px_per_mm;
        let y1 = y0 - a.error[axes[1]] * scale * px_per_mm;
        arrow(&mut s, x0, y0, x1, y1, region_colour(a.region));
    }
    // The scale arrow, bottom right inside the frame.
    let len_px = reference_mm * scale * px_per_mm;
    let x1 = sx(extent.max[0]) - 10.0;
    let y0 = sy(extent.min[1]) - 12.0;
    arrow(&mut s, x1 - len_px, y0, x1, y0, "#000");
    let _ = write!(
        s,
        r#"<text x="{x1:.1}" y="{ty:.1}" text-anchor="end" class="tick">{r} mm error (arrows ×{scale})</text></svg>"#,
        ty = y0 - 8.0,
        r = reference_mm,
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_markup_characters() {
        assert_eq!(
            escape(r#"<a href="x">&'</a>"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;"
        );
        assert_eq!(escape("a\u{1}b"), "a\u{fffd}b");
    }

    #[test]
    fn nice_numbers() {
        assert_eq!(nice_step(10.0, 5.0), 2.0);
        assert_eq!(nice_step(0.7, 5.0), 0.1);
        assert_eq!(nice_floor(37.0), 20.0);
        assert_eq!(nice_floor(0.6), 0.5);
        assert_eq!(nice_floor(1.0), 1.0);
    }

    #[test]
    fn quartiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.25), 2.0);
        assert_eq!(quantile(&[1.0, 2.0], 0.5), 1.5);
    }
}
