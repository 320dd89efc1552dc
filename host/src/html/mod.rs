//! The calibration report as one self-contained HTML page: the numbers of `report.json`
//! with inline SVG charts (Fig. 10 of the paper, per-point error distributions, error vectors
//! in the cell), the parameter table and the identifiability summary.
//!
//! The page fetches nothing: no scripts, fonts or style sheets, every chart is inline SVG
//! written by [`svg`]. It is written as well-formed XHTML-compatible HTML5 (every element
//! closed, attributes quoted, only the five XML entities), so an XML parser reads it too.

pub mod svg;

use std::fmt::Write;

use robcal_sdk::kinematics::Chain;

use crate::identification::{ErrorStats, Observation, position_errors};
use crate::report::{CalibrationSummary, PointError, Report, ValidationResult};
use svg::{Arrow, BarGroup, BoxGroup, Extent, escape};

/// One input file of the report and its SHA-256.
#[derive(Debug, Clone, PartialEq)]
pub struct InputFile {
    /// What the file is (`job`, `robot model`, `measurements`).
    pub role: String,
    /// Its path as given.
    pub path: String,
    /// SHA-256 of its bytes, lower-case hex.
    pub sha256: String,
}

impl InputFile {
    /// Reads `path` and hashes it.
    pub fn read(role: &str, path: &std::path::Path) -> anyhow::Result<Self> {
        let bytes = std::fs::read(path)
            .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
        Ok(InputFile {
            role: role.to_string(),
            path: path.display().to_string(),
            sha256: crate::report::sha256_hex(&bytes),
        })
    }
}

/// The errors of one region, for the charts: Eq. 8 statistics and the per-point errors.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionErrors {
    /// Region name.
    pub name: String,
    /// One line on how the region was calibrated and evaluated.
    pub detail: String,
    /// Eq. 8 of the first series (before calibration).
    pub before: ErrorStats,
    /// Eq. 8 of the second series (after calibration).
    pub after: ErrorStats,
    /// Per point |M − P| of the first series (mm).
    pub before_errors_mm: Vec<f64>,
    /// Per point |M − P| of the second series (mm).
    pub after_errors_mm: Vec<f64>,
    /// Per point position and error vectors.
    pub points: Vec<PointError>,
}

impl RegionErrors {
    /// The errors of `observations` for `chain` at δ `before` and δ `after`.
    pub fn from_observations(
        name: &str,
        detail: &str,
        chain: &Chain,
        before: &[f64],
        after: &[f64],
        observations: &[Observation],
    ) -> Self {
        let before_errors_mm = position_errors(chain, before, observations);
        let after_errors_mm = position_errors(chain, after, observations);
        RegionErrors {
            name: name.to_string(),
            detail: detail.to_string(),
            before: ErrorStats::of(&before_errors_mm),
            after: ErrorStats::of(&after_errors_mm),
            before_errors_mm,
            after_errors_mm,
            points: PointError::of(chain, before, after, observations),
        }
    }
}

/// Everything the page shows. Build it with [`Page::from_report`] (for `robcal run`) or
/// field by field (for `identify` and `evaluate`), then [`Page::render`].
#[derive(Debug, Clone)]
pub struct Page {
    /// Page heading (escaped on output).
    pub title: String,
    /// The job as label–value rows (robot, components, seed, date, …).
    pub facts: Vec<(String, String)>,
    /// Input files with their SHA-256.
    pub inputs: Vec<InputFile>,
    /// Names of the two series compared, e.g. `before calibration`, `after calibration`.
    pub series: [String; 2],
    /// What the per-region points are (e.g. "held-out points, not used to calibrate").
    pub points_note: String,
    /// Per region errors.
    pub regions: Vec<RegionErrors>,
    /// The identification, when there was one.
    pub calibration: Option<CalibrationSummary>,
    /// Validation of compensated targets, when run.
    pub validation: Vec<ValidationResult>,
}

/// Style sheet of the page: system fonts only.
const STYLE: &str = "
body { font-family: system-ui, 'Segoe UI', Helvetica, Arial, sans-serif; margin: 24px auto;
  max-width: 1220px; color: #222; font-size: 15px; line-height: 1.4; }
h1 { font-size: 24px; margin-bottom: 4px; }
h2 { font-size: 19px; margin-top: 32px; border-bottom: 1px solid #ccc; padding-bottom: 4px; }
table { border-collapse: collapse; margin: 8px 0; font-size: 14px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: left; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.flag td { background: #fff4e0; }
code, .hash { font-family: ui-monospace, Menlo, Consolas, monospace; font-size: 13px; }
.row { display: flex; flex-wrap: wrap; gap: 16px; align-items: flex-start; }
.note { color: #555; font-size: 14px; max-width: 1100px; }
svg.chart { background: #fff; border: 1px solid #e0e0e0; }
svg text { font-family: system-ui, Helvetica, Arial, sans-serif; fill: #222; }
svg text.tick { font-size: 12px; }
svg text.axis { font-size: 13px; }
svg text.legend { font-size: 13px; }
svg text.group { font-size: 13px; }
svg text.value { font-size: 11px; }
.swatch { display: inline-block; width: 12px; height: 12px; margin-right: 4px; vertical-align: middle; }
";

/// `v` in mm with three decimals.
fn mm(v: f64) -> String {
    format!("{v:.3} mm")
}

/// An observability index: scientific notation, or why it is zero.
fn index(v: f64) -> String {
    if v == 0.0 {
        "0 (rank-deficient)".to_string()
    } else {
        format!("{v:.4e}")
    }
}

/// `mean ± σ` in mm.
fn mean_sd(s: &ErrorStats) -> String {
    format!("{:.3} ± {:.3} mm", s.mean, s.std_dev)
}

impl Page {
    /// The page of a `robcal run` report.
    pub fn from_report(report: &Report) -> Page {
        let job = &report.job;
        let mut facts = vec![
            ("job".to_string(), job.name.clone()),
            ("robot".to_string(), job.robot.clone()),
        ];
        for c in &job.components {
            let value = match &c.library {
                Some(l) => format!(
                    "{} (library {} {}, built against robcal-sdk {})",
                    c.name, l.library, l.version, l.sdk_version
                ),
                None => c.name.clone(),
            };
            facts.push((c.kind.clone(), value));
        }
        facts.push(("seed".to_string(), job.seed.to_string()));
        facts.push(("date".to_string(), job.date.clone()));
        facts.push(("robcal".to_string(), job.robcal_version.clone()));
        let regions = report
            .regions
            .iter()
            .map(|r| RegionErrors {
                name: r.name.clone(),
                detail: format!(
                    "{:.0} mm cube; calibrated on {} points ({} iterations, stopped on {}, Jacobian rank {}); evaluated on {} points",
                    r.side_mm, r.calibration_points, r.iterations, r.stop, r.rank, r.evaluation_points
                ),
                before: r.before,
                after: r.after,
                before_errors_mm: r.before_errors_mm.clone(),
                after_errors_mm: r.after_errors_mm.clone(),
                points: r.points.clone(),
            })
            .collect();
        Page {
            title: job.name.clone(),
            facts,
            inputs: vec![InputFile {
                role: "job".to_string(),
                path: job.file.clone(),
                sha256: job.file_sha256.clone(),
            }],
            series: [
                "before calibration".to_string(),
                "after calibration".to_string(),
            ],
            points_note: "Each region is calibrated on its own points and evaluated on held-out \
                          points drawn inside the same cube (not used to calibrate). \
                          \u{201c}Before\u{201d} is the nominal model with only its base \
                          placement fitted, once for the whole cell."
                .to_string(),
            regions,
            calibration: Some(report.calibration.clone()),
            validation: report.validation.clone(),
        }
    }

    /// The whole page as HTML text.
    pub fn render(&self) -> String {
        let mut h = String::new();
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"/>\n\
             <title>robcal report: {t}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
             <h1>Calibration report: {t}</h1>\n",
            t = escape(&self.title)
        );
        self.job_section(&mut h);
        self.region_section(&mut h);
        self.distribution_section(&mut h);
        self.vector_section(&mut h);
        self.validation_section(&mut h);
        self.calibration_section(&mut h);
        h.push_str("</body>\n</html>\n");
        h
    }

    fn job_section(&self, h: &mut String) {
        h.push_str("<section id=\"job\">\n<h2>Job</h2>\n<table>\n");
        for (k, v) in &self.facts {
            let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
        }
        h.push_str("</table>\n");
        if !self.inputs.is_empty() {
            h.push_str(
                "<table class=\"inputs\">\n<tr><th>input</th><th>file</th><th>SHA-256</th></tr>\n",
            );
            for f in &self.inputs {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td><code>{}</code></td><td class=\"hash\">{}</td></tr>",
                    escape(&f.role),
                    escape(&f.path),
                    escape(&f.sha256)
                );
            }
            h.push_str("</table>\n");
        }
        h.push_str("</section>\n");
    }

    fn series_names(&self) -> [&str; 2] {
        [self.series[0].as_str(), self.series[1].as_str()]
    }

    fn region_section(&self, h: &mut String) {
        h.push_str(
            "<section id=\"regions\">\n<h2>Mean position error per region (Eq. 8, Fig. 10)</h2>\n",
        );
        let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(&self.points_note));
        let groups: Vec<BarGroup> = self
            .regions
            .iter()
            .map(|r| BarGroup {
                name: r.name.clone(),
                values: vec![Some(r.before), Some(r.after)],
            })
            .collect();
        h.push_str("<div class=\"row\">\n");
        h.push_str(&svg::bar_chart(
            "Mean position error Ē ± σ per region",
            &self.series_names(),
            &groups,
        ));
        let _ = write!(
            h,
            "\n<table class=\"eq8\">\n<tr><th>region</th><th class=\"num\">points</th><th class=\"num\">{a}<br/>Ē ± σ</th><th class=\"num\">{b}<br/>Ē ± σ</th><th class=\"num\">{b}<br/>max</th></tr>\n",
            a = escape(&self.series[0]),
            b = escape(&self.series[1])
        );
        for r in &self.regions {
            let _ = writeln!(
                h,
                "<tr data-region=\"{n}\"><td title=\"{d}\">{n}</td><td class=\"num\">{p}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
                mean_sd(&r.before),
                mean_sd(&r.after),
                mm(r.after.max),
                n = escape(&r.name),
                d = escape(&r.detail),
                p = r.before.n,
            );
        }
        h.push_str("</table>\n</div>\n<ul class=\"note\">\n");
        for r in &self.regions {
            let _ = writeln!(
                h,
                "<li><b>{}</b>: {}</li>",
                escape(&r.name),
                escape(&r.detail)
            );
        }
        h.push_str("</ul>\n</section>\n");
    }

    fn distribution_section(&self, h: &mut String) {
        h.push_str("<section id=\"distribution\">\n<h2>Per-point errors</h2>\n");
        let groups: Vec<BoxGroup> = self
            .regions
            .iter()
            .map(|r| BoxGroup {
                name: r.name.clone(),
                errors: vec![r.before_errors_mm.clone(), r.after_errors_mm.clone()],
            })
            .collect();
        h.push_str(&svg::box_plot(
            "Distribution of per-point position errors",
            &self.series_names(),
            &groups,
        ));
        h.push_str(
            "\n<p class=\"note\">Box: quartiles; thick line: median; whiskers: smallest and \
             largest error; dots: the points. Logarithmic axis, so errors before and after \
             calibration can be read on one chart.</p>\n</section>\n",
        );
    }

    fn vector_section(&self, h: &mut String) {
        h.push_str("<section id=\"vectors\">\n<h2>Error vectors in the cell</h2>\n");
        let arrows = |after: bool| -> Vec<Arrow> {
            self.regions
                .iter()
                .enumerate()
                .flat_map(|(i, r)| {
                    r.points.iter().map(move |p| Arrow {
                        region: i,
                        at: p.measured_mm,
                        error: if after { p.after_mm } else { p.before_mm },
                    })
                })
                .collect()
        };
        let (before, after) = (arrows(false), arrows(true));
        if before.is_empty() {
            h.push_str("<p>No per-point data.</p>\n</section>\n");
            return;
        }
        h.push_str("<p class=\"note\">Regions: ");
        for (i, r) in self.regions.iter().enumerate() {
            let _ = write!(
                h,
                "<span class=\"swatch\" style=\"background:{}\"></span>{} &#160; ",
                svg::region_colour(i),
                escape(&r.name)
            );
        }
        h.push_str(
            "<br/>Each arrow starts at a point's measured position M and shows its error \
             vector ΔP = M − P (where the robot is relative to where the model puts it), \
             magnified by the factor stated on each view; all coordinates in the measuring \
             frame. Top view: x–y; side view: x–z.</p>\n<div class=\"row\">\n",
        );
        let views = [("top view (x–y)", [0, 1]), ("side view (x–z)", [0, 2])];
        for (label, list) in [(&self.series[0], &before), (&self.series[1], &after)] {
            let longest = list
                .iter()
                .map(|a| {
                    (a.error[0] * a.error[0] + a.error[1] * a.error[1] + a.error[2] * a.error[2])
                        .sqrt()
                })
                .fold(0.0, f64::max)
                .max(1e-6);
            for (view, axes) in views {
                let extent = Extent::of(&before, axes);
                // The longest arrow spans about a tenth of the view.
                let scale = svg::nice_floor(0.1 * extent.size() / longest);
                let reference = svg::nice_floor(longest);
                h.push_str(&svg::vector_view(
                    &format!("{label}: {view}, arrows ×{scale}"),
                    list,
                    axes,
                    extent,
                    scale,
                    reference,
                ));
                h.push('\n');
            }
        }
        h.push_str("</div>\n</section>\n");
    }

    fn validation_section(&self, h: &mut String) {
        if self.validation.is_empty() {
            return;
        }
        let has_iterated = self.validation.iter().any(|v| v.iterated.is_some());
        let mut series = vec!["uncompensated", "compensated"];
        if has_iterated {
            series.push("compensated, iterated");
        }
        h.push_str("<section id=\"validation\">\n<h2>Validation: compensated targets</h2>\n");
        h.push_str(
            "<p class=\"note\">New targets per region, sent as they are (nominal inverse \
             kinematics), compensated by pose redefinition (Eq. 7), and compensated with \
             iteration; distance from the measured position to the target.</p>\n<div class=\"row\">\n",
        );
        let groups: Vec<BarGroup> = self
            .validation
            .iter()
            .map(|v| {
                let mut values = vec![Some(v.uncompensated), Some(v.compensated)];
                if has_iterated {
                    values.push(v.iterated);
                }
                BarGroup {
                    name: v.region.clone(),
                    values,
                }
            })
            .collect();
        h.push_str(&svg::bar_chart(
            "Distance to target Ē ± σ per region",
            &series,
            &groups,
        ));
        h.push_str(
            "\n<table class=\"validation\">\n<tr><th>region</th><th class=\"num\">targets</th><th class=\"num\">uncompensated</th><th class=\"num\">compensated</th><th class=\"num\">iterated</th></tr>\n",
        );
        for v in &self.validation {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
                escape(&v.region),
                v.targets,
                mean_sd(&v.uncompensated),
                mean_sd(&v.compensated),
                v.iterated.as_ref().map_or("–".to_string(), mean_sd)
            );
        }
        h.push_str("</table>\n</div>\n</section>\n");
    }

    fn calibration_section(&self, h: &mut String) {
        let Some(c) = &self.calibration else {
            return;
        };
        h.push_str("<section id=\"parameters\">\n<h2>Identified parameters</h2>\n");
        let _ = writeln!(
            h,
            "<p class=\"note\">Identification over {n} points: {it} iterations, stopped on \
             {stop}; final cost ½‖r‖² = {cost:.4} mm²; residual σ̂ = {sigma}. Fit before: {b}; \
             after: {a}.</p>",
            n = c.fit_after.n,
            it = c.iterations,
            stop = escape(&c.stop),
            cost = c.final_cost,
            sigma = mm(c.sigma),
            b = mean_sd(&c.fit_before),
            a = mean_sd(&c.fit_after),
        );
        h.push_str(
            "<table class=\"parameters\">\n<tr><th>parameter</th><th class=\"num\">nominal</th><th class=\"num\">δ</th><th class=\"num\">standard error</th><th>identifiable</th><th>at a bound</th></tr>\n",
        );
        for p in &c.parameters {
            let unit = escape(&p.unit);
            let flag = !p.identifiable || p.at_bound;
            let _ = writeln!(
                h,
                "<tr{cls} data-parameter=\"{name}\"><td><code>{name}</code></td><td class=\"num\">{nom:.4} {unit}</td><td class=\"num\">{d:.5} {unit}</td><td class=\"num\">{se}</td><td>{id}</td><td>{b}</td></tr>",
                cls = if flag { " class=\"flag\"" } else { "" },
                name = escape(&p.name),
                nom = p.nominal,
                d = p.delta,
                se = p
                    .std_error
                    .map_or("not fitted".to_string(), |e| format!("{e:.5} {unit}")),
                id = if p.identifiable { "yes" } else { "no" },
                b = if p.at_bound { "yes" } else { "no" },
            );
        }
        h.push_str("</table>\n");
        let at_bound: Vec<String> = c
            .parameters
            .iter()
            .filter(|p| p.at_bound)
            .map(|p| escape(&p.name))
            .collect();
        let _ = writeln!(
            h,
            "<p>Parameters at a bound: {}.</p>",
            if at_bound.is_empty() {
                "none".to_string()
            } else {
                at_bound.join(", ")
            }
        );
        let id = &c.identifiability;
        let cond = if id.condition_number.is_finite() {
            format!("{:.4e}", id.condition_number)
        } else {
            "∞ (rank-deficient)".to_string()
        };
        let _ = writeln!(
            h,
            "<h2>Identifiability</h2>\n<table class=\"identifiability\">\n\
             <tr><th>rank</th><td class=\"num\">{r} of {n} parameters</td></tr>\n\
             <tr><th>condition number σmax/σmin</th><td class=\"num\">{cond}</td></tr>\n\
             <tr><th>O1 = (∏σ)^(1/n)/√m</th><td class=\"num\">{o1}</td></tr>\n\
             <tr><th>O2 = σmin/σmax</th><td class=\"num\">{o2}</td></tr>\n\
             <tr><th>O3 = σmin</th><td class=\"num\">{o3}</td></tr>\n\
             <tr><th>O4 = σmin²/σmax</th><td class=\"num\">{o4}</td></tr>\n</table>",
            r = id.rank,
            n = id.parameters,
            o1 = index(id.o1),
            o2 = index(id.o2),
            o3 = index(id.o3),
            o4 = index(id.o4),
        );
        if id.groups.is_empty() {
            h.push_str("<p>Every parameter can be told apart from the others.</p>\n");
        } else {
            h.push_str("<p>Groups that cannot be told apart (they move the TCP in linearly dependent ways):</p>\n<ul>\n");
            for g in &id.groups {
                let names: Vec<String> = g.iter().map(|n| escape(n)).collect();
                let _ = writeln!(h, "<li><code>{}</code></li>", names.join(", "));
            }
            h.push_str("</ul>\n");
        }
        if !id.unidentifiable.is_empty() {
            let names: Vec<String> = id.unidentifiable.iter().map(|n| escape(n)).collect();
            let _ = writeln!(
                h,
                "<p>Dropped from the fit (one per null-space direction): <code>{}</code>.</p>",
                names.join(", ")
            );
        }
        let sv: Vec<String> = id
            .singular_values
            .iter()
            .map(|v| format!("{v:.4e}"))
            .collect();
        let _ = writeln!(
            h,
            "<details><summary>Singular values of the identification Jacobian (mm per mm or per rad)</summary><p class=\"hash\">{}</p></details>\n</section>",
            sv.join(" ")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: &[f64]) -> ErrorStats {
        ErrorStats::of(v)
    }

    #[test]
    fn user_text_is_escaped_everywhere() {
        let evil = "<script>alert('x')</script>&";
        let page = Page {
            title: evil.to_string(),
            facts: vec![(evil.to_string(), evil.to_string())],
            inputs: vec![InputFile {
                role: evil.to_string(),
                path: evil.to_string(),
                sha256: "00".to_string(),
            }],
            series: [evil.to_string(), "after".to_string()],
            points_note: evil.to_string(),
            regions: vec![RegionErrors {
                name: evil.to_string(),
                detail: evil.to_string(),
                before: stats(&[1.0, 2.0]),
                after: stats(&[0.1, 0.2]),
                before_errors_mm: vec![1.0, 2.0],
                after_errors_mm: vec![0.1, 0.2],
                points: vec![PointError {
                    measured_mm: [0.0, 0.0, 0.0],
                    before_mm: [1.0, 0.0, 0.0],
                    after_mm: [0.1, 0.0, 0.0],
                }],
            }],
            calibration: None,
            validation: vec![],
        };
        let html = page.render();
        assert!(!html.contains("<script"), "unescaped tag in the page");
        assert!(html.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;&amp;"));
    }
}
