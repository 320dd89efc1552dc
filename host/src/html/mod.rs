//! The calibration report as one self-contained HTML page: the numbers of `report.json`
//! with inline SVG charts (Fig. 10 of the paper, the held-out sets, the plan's points and
//! orientations, per-point error distributions, error vectors in the cell), the parameter
//! table and the identifiability summary, and ISO 9283's pose accuracy and repeatability when
//! the run measured them.
//!
//! The page fetches nothing: no scripts, fonts or style sheets, every chart is inline SVG
//! written by [`svg`]. It is written with [`maud`] as well-formed XHTML-compatible HTML5
//! (every element closed, attributes quoted, only the five XML entities), so an XML parser
//! reads it too.

pub mod evaluation;
mod gate;
pub mod held_out;
pub mod iso9283;
pub mod plan;
pub mod svg;

use maud::{DOCTYPE, Markup, PreEscaped, html};
use robcal_sdk::kinematics::Chain;

use crate::identification::{ErrorStats, Observation, position_errors};
use crate::report::plan::PlanReport;
use crate::report::{CalibrationSummary, PointError, Report, ValidationResult, parameter_value};
use held_out::HeldOutBlocks;
use svg::{Arrow, BarGroup, BoxGroup, Extent, Text};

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
    /// ISO 9283 pose accuracy and repeatability, when run.
    pub iso9283: Option<crate::iso9283::Iso9283Report>,
    /// Per region, the held-out sets at the nominal orientation, across orientations and
    /// outside the cube (empty when there are none).
    pub held_out: Vec<HeldOutBlocks>,
    /// The plan the points were acquired on, when the page is of a run.
    pub plan: Option<PlanReport>,
}

/// Style sheet of the page: system fonts only.
const STYLE: &str = "
body { font-family: system-ui, 'Segoe UI', Helvetica, Arial, sans-serif; margin: 24px auto;
  max-width: 1220px; color: #222; font-size: 15px; line-height: 1.4; }
h1 { font-size: 24px; margin-bottom: 4px; }
h2 { font-size: 19px; margin-top: 32px; border-bottom: 1px solid #ccc; padding-bottom: 4px; }
h3 { font-size: 16px; margin: 20px 0 2px; }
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

/// The `<meta>` elements, written the XML way (maud writes void elements the HTML way).
const META: PreEscaped<&str> = PreEscaped(concat!(
    r#"<meta charset="utf-8"/>"#,
    r#"<meta name="viewport" content="width=device-width, initial-scale=1"/>"#
));

/// A line break written the XML way (as [`META`]).
const BR: PreEscaped<&str> = PreEscaped("<br/>");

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
            iso9283: report.iso9283.clone(),
            held_out: report.regions.iter().map(HeldOutBlocks::from).collect(),
            plan: Some(report.plan.clone()),
        }
    }

    /// The whole page as HTML text.
    pub fn render(&self) -> String {
        html! {
            (DOCTYPE)
            html lang="en" {
                head {
                    (META)
                    title { "robcal report: " (Text(&self.title)) }
                    style { (PreEscaped(STYLE)) }
                }
                body {
                    h1 { "Calibration report: " (Text(&self.title)) }
                    (self.job_section())
                    (self.region_section())
                    (held_out::section(&self.held_out, self.plan.as_ref()))
                    @if let Some(plan) = &self.plan { (plan::section(plan)) }
                    (self.distribution_section())
                    (self.vector_section())
                    (self.validation_section())
                    @if let Some(iso) = &self.iso9283 { (iso9283::section(iso)) }
                    (self.calibration_section())
                    (gate::gate_section(self.calibration.as_ref().and_then(|c| c.gate.as_ref())))
                }
            }
        }
        .into_string()
    }

    fn job_section(&self) -> Markup {
        html! {
            section id="job" {
                h2 { "Job" }
                table { @for (k, v) in &self.facts { tr { th { (Text(k)) } td { (Text(v)) } } } }
                @if !self.inputs.is_empty() {
                    table.inputs {
                        tr { th { "input" } th { "file" } th { "SHA-256" } }
                        @for f in &self.inputs {
                            tr {
                                td { (Text(&f.role)) } td { code { (Text(&f.path)) } }
                                td.hash { (Text(&f.sha256)) }
                            }
                        }
                    }
                }
            }
        }
    }

    fn series_names(&self) -> [&str; 2] {
        [self.series[0].as_str(), self.series[1].as_str()]
    }

    fn region_section(&self) -> Markup {
        let groups: Vec<BarGroup> = self
            .regions
            .iter()
            .map(|r| BarGroup {
                name: r.name.clone(),
                values: vec![Some(r.before), Some(r.after)],
            })
            .collect();
        let [a, b] = self.series_names();
        let chart = svg::bar_chart(
            "Mean position error Ē ± σ per region",
            &self.series_names(),
            &groups,
        );
        html! {
            section id="regions" {
                h2 { "Mean position error per region (Eq. 8, Fig. 10)" }
                p.note { (Text(&self.points_note)) }
                div.row {
                    (chart)
                    table.eq8 {
                        tr {
                            th { "region" } th.num { "points" } th.num { (Text(a)) (BR) "Ē ± σ" }
                            th.num { (Text(b)) (BR) "Ē ± σ" } th.num { (Text(b)) (BR) "max" }
                        }
                        @for r in &self.regions {
                            tr data-region=(Text(&r.name)) {
                                td title=(Text(&r.detail)) { (Text(&r.name)) }
                                td.num { (r.before.n) } td.num { (mean_sd(&r.before)) }
                                td.num { (mean_sd(&r.after)) } td.num { (mm(r.after.max)) }
                            }
                        }
                    }
                }
                ul.note {
                    @for r in &self.regions { li { b { (Text(&r.name)) } ": " (Text(&r.detail)) } }
                }
            }
        }
    }

    fn distribution_section(&self) -> Markup {
        let groups: Vec<BoxGroup> = self
            .regions
            .iter()
            .map(|r| BoxGroup {
                name: r.name.clone(),
                errors: vec![r.before_errors_mm.clone(), r.after_errors_mm.clone()],
            })
            .collect();
        let chart = svg::box_plot(
            "Distribution of per-point position errors",
            &self.series_names(),
            &groups,
        );
        html! {
            section id="distribution" {
                h2 { "Per-point errors" }
                (chart)
                p.note {
                    "Box: quartiles; thick line: median; whiskers: smallest and largest error; \
                     dots: the points. Logarithmic axis, so errors before and after calibration \
                     can be read on one chart."
                }
            }
        }
    }

    fn vector_section(&self) -> Markup {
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
        let views = [("top view (x–y)", [0, 1]), ("side view (x–z)", [0, 2])];
        let mut charts = Vec::new();
        for (label, list) in [(&self.series[0], &before), (&self.series[1], &after)] {
            let longest = list
                .iter()
                .map(|a| a.error.iter().map(|e| e * e).sum::<f64>().sqrt())
                .fold(0.0, f64::max)
                .max(1e-6);
            for (view, axes) in views {
                let extent = Extent::of(&before, axes);
                // The longest arrow spans about a tenth of the view.
                let scale = svg::nice_floor(0.1 * extent.size() / longest);
                charts.push(svg::vector_view(
                    &format!("{label}: {view}, arrows ×{scale}"),
                    list,
                    axes,
                    extent,
                    scale,
                    svg::nice_floor(longest),
                ));
            }
        }
        html! {
            section id="vectors" {
                h2 { "Error vectors in the cell" }
                @if before.is_empty() {
                    p { "No per-point data." }
                } @else {
                    p.note {
                        "Regions: "
                        @for (i, r) in self.regions.iter().enumerate() {
                            span.swatch style={ "background:" (svg::region_colour(i)) } {}
                            (Text(&r.name)) " \u{a0} "
                        }
                        (BR)
                        "Each arrow starts at a point's measured position M and shows its error \
                         vector ΔP = M − P (where the robot is relative to where the model puts \
                         it), magnified by the factor stated on each view; all coordinates in the \
                         measuring frame. Top view: x–y; side view: x–z."
                    }
                    div.row { @for chart in &charts { (chart) } }
                }
            }
        }
    }

    fn validation_section(&self) -> Markup {
        if self.validation.is_empty() {
            return html! {};
        }
        let has_iterated = self.validation.iter().any(|v| v.iterated.is_some());
        let series = ["uncompensated", "compensated", "compensated, iterated"];
        let groups: Vec<BarGroup> = self
            .validation
            .iter()
            .map(|v| BarGroup {
                name: v.region.clone(),
                values: [Some(v.uncompensated), Some(v.compensated)]
                    .into_iter()
                    .chain(has_iterated.then_some(v.iterated))
                    .collect(),
            })
            .collect();
        let chart = svg::bar_chart(
            "Distance to target Ē ± σ per region",
            &series[..2 + has_iterated as usize],
            &groups,
        );
        html! {
            section id="validation" {
                h2 { "Validation: compensated targets" }
                p.note {
                    "New targets per region, sent as they are (nominal inverse kinematics), \
                     compensated by pose redefinition (Eq. 7), and compensated with iteration; \
                     distance from the measured position to the target."
                }
                div.row {
                    (chart)
                    table.validation {
                        tr {
                            th { "region" } th.num { "targets" } th.num { "uncompensated" }
                            th.num { "compensated" } th.num { "iterated" }
                        }
                        @for v in &self.validation {
                            tr {
                                td { (Text(&v.region)) } td.num { (v.targets) }
                                td.num { (mean_sd(&v.uncompensated)) }
                                td.num { (mean_sd(&v.compensated)) }
                                td.num { (v.iterated.as_ref().map_or("–".to_string(), mean_sd)) }
                            }
                        }
                    }
                }
            }
        }
    }

    fn calibration_section(&self) -> Markup {
        let Some(c) = &self.calibration else {
            return html! {};
        };
        let id = &c.identifiability;
        let cond = if id.condition_number.is_finite() {
            format!("{:.4e}", id.condition_number)
        } else {
            "∞ (rank-deficient)".to_string()
        };
        let at_bound: Vec<String> = c
            .parameters
            .iter()
            .filter(|p| p.at_bound)
            .map(|p| p.name.clone())
            .collect();
        let yes_no = |b: bool| if b { "yes" } else { "no" };
        html! {
            section id="parameters" {
                h2 { "Identified parameters" }
                p.note {
                    "Identification over " (c.fit_after.n) " points: " (c.iterations)
                    " iterations, stopped on " (Text(&c.stop))
                    (format_args!("; final cost ½‖r‖² = {:.4} mm²", c.final_cost))
                    "; residual σ̂ = " (mm(c.sigma)) ". Fit before: " (mean_sd(&c.fit_before))
                    "; after: " (mean_sd(&c.fit_after)) "."
                }
                table.parameters {
                    tr {
                        th { "parameter" } th.num { "nominal" } th.num { "δ" }
                        th.num { "standard error" } th { "identifiable" } th { "at a bound" }
                    }
                    @for p in &c.parameters {
                        @let unit = Text(&p.unit);
                        @let flag = !p.identifiable || p.at_bound;
                        tr class=[flag.then_some("flag")] data-parameter=(Text(&p.name)) {
                            td { code { (Text(&p.name)) } }
                            td.num { (parameter_value(p.nominal, &p.unit, 4)) " " (unit) }
                            td.num { (parameter_value(p.delta, &p.unit, 5)) " " (unit) }
                            td.num {
                                @if let Some(e) = p.std_error { (parameter_value(e, &p.unit, 5)) " " (unit) }
                                @else { "not fitted" }
                            }
                            td { (yes_no(p.identifiable)) } td { (yes_no(p.at_bound)) }
                        }
                    }
                }
                p {
                    "Parameters at a bound: "
                    @if at_bound.is_empty() { "none" } @else { (Text(&at_bound.join(", "))) } "."
                }
                h2 { "Identifiability" }
                table.identifiability {
                    tr { th { "rank" } td.num { (id.rank) " of " (id.parameters) " parameters" } }
                    tr { th { "condition number σmax/σmin" } td.num { (cond) } }
                    tr { th { "O1 = (∏σ)^(1/n)/√m" } td.num { (index(id.o1)) } }
                    tr { th { "O2 = σmin/σmax" } td.num { (index(id.o2)) } }
                    tr { th { "O3 = σmin" } td.num { (index(id.o3)) } }
                    tr { th { "O4 = σmin²/σmax" } td.num { (index(id.o4)) } }
                }
                @if id.groups.is_empty() {
                    p { "Every parameter can be told apart from the others." }
                } @else {
                    p {
                        "Groups that cannot be told apart (they move the TCP in linearly \
                         dependent ways):"
                    }
                    ul { @for g in &id.groups { li { code { (Text(&g.join(", "))) } } } }
                }
                @if !id.unidentifiable.is_empty() {
                    p {
                        "Dropped from the fit (one per null-space direction): "
                        code { (Text(&id.unidentifiable.join(", "))) } "."
                    }
                }
                details {
                    summary {
                        "Singular values of the identification Jacobian (mm per mm or per rad)"
                    }
                    p.hash {
                        @for (i, v) in id.singular_values.iter().enumerate() {
                            @if i > 0 { " " } (format_args!("{v:.4e}"))
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: &[f64]) -> ErrorStats {
        ErrorStats::of(v)
    }

    /// A plan of one region named `name`, one point of each kind.
    fn evil_plan(name: &str) -> PlanReport {
        use crate::report::plan::{PlanPoint, RegionPlan};
        let point = |role, set| PlanPoint {
            index: Some(0),
            role,
            set,
            position_mm: [0.0, 0.0, 0.0],
            orientation_deg: [0.0, 90.0, 0.0],
            tool_axis: [0.0, 0.0, -1.0],
            tilt_deg: 0.0,
        };
        PlanReport {
            cone_deg: 30.0,
            turn_deg: 90.0,
            orientation_spread_deg: 30.0,
            spread_turn_deg: 90.0,
            pool: 10,
            criterion: "D".to_string(),
            outside_margin_mm: 200.0,
            tool_axis: [1.0, 0.0, 0.0],
            regions: vec![RegionPlan {
                name: name.to_string(),
                center_mm: [0.0; 3],
                side_mm: 100.0,
                orientation_deg: [0.0, 90.0, 0.0],
                design: None,
                points: vec![
                    point("calibration", None),
                    point("held-out", Some("outside")),
                    point("validation", None),
                ],
            }],
        }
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
            iso9283: None,
            held_out: vec![HeldOutBlocks {
                region: evil.to_string(),
                at_orientation: Some(crate::report::HeldOutResult {
                    points: 2,
                    before: stats(&[1.0, 2.0]),
                    after: stats(&[0.1, 0.2]),
                }),
                across_orientations: None,
                outside: None,
            }],
            plan: Some(evil_plan(evil)),
        };
        let html = page.render();
        assert!(!html.contains("<script"), "unescaped tag in the page");
        assert!(html.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;&amp;"));
    }
}
