//! The report page's plan view: per region, a top (x–y) and a side (x–z) view of the cube in
//! the nominal base frame with every calibration point and its tool axis, the held-out sets
//! and the validation targets marked apart, and the orientation design the planner computed.

use maud::{Markup, html};

use super::svg::{self, Px, Text};
use crate::report::plan::{PlanPoint, PlanReport, RegionPlan};

/// Marker colours: calibration points, held-out points, validation targets. The calibration
/// colour is used nowhere else on the page.
pub const PLAN_COLOURS: [&str; 3] = ["#1d4e89", "#d95f02", "#7570b3"];

/// Drawn length of the tool axis in 3-D (px): its projection shows the tilt out of the view.
pub const TOOL_PX: f64 = 36.0;

/// The views of a region: title, the two axes shown (0 = x, 1 = y, 2 = z), name.
const VIEWS: [(&str, [usize; 2], &str); 2] = [
    ("top view (x–y)", [0, 1], "top"),
    ("side view (x–z)", [0, 2], "side"),
];

/// The section: what was planned, the design table, and the views of every region.
pub fn section(plan: &PlanReport) -> Markup {
    let designed = plan.regions.iter().any(|r| r.design.is_some());
    html! {
        section id="plan" {
            h2 { "Plan: calibration points and their orientations" }
            p.note {
                @if designed {
                    "Each cube position keeps its place; its tool orientation was chosen within "
                    (format_args!("{}° of the nominal tool axis and ±{}° about it", plan.cone_deg, plan.turn_deg))
                    " from a pool of feasible candidate poses (" (plan.pool) " asked for per \
                     volume), maximising the " (Text(&plan.criterion)) " criterion on the \
                     column-scaled position Jacobian of the error parameters (larger is better)."
                } @else {
                    "Every calibration point at the nominal orientation (no cone)."
                }
                " Held-out and validation points are drawn at random orientations within "
                (format_args!("{}° and ±{}°", plan.orientation_spread_deg, plan.spread_turn_deg))
                "; outside points lie up to " (format_args!("{} mm", plan.outside_margin_mm))
                " outside the cube. Positions in the nominal model's base frame (mm)."
            }
            (design_table(plan))
            @if designed {
                p.note {
                    "Candidates: feasible poses in the volume's pool; dimension: the parameter \
                     directions the pool identifies, over which the criterion is taken. Chosen: \
                     the plan's orientations; nominal: the tool at the nominal orientation at \
                     every position (singular when one orientation leaves directions \
                     unidentified); random: one random feasible orientation per position."
                }
            }
            p.note {
                "Top and side views of each cube (dashed; dotted: the outside margin). Each \
                 calibration point is a dot at the TCP with its tool drawn as a line towards the \
                 flange, " (TOOL_PX) " px long in 3-D: a short line in the top view is a tool \
                 close to vertical."
            }
            (legend())
            @for region in &plan.regions {
                div.plan-region data-region=(Text(&region.name)) {
                    h3 { (Text(&region.name)) }
                    p.note { (Text(&region_summary(region))) }
                    div.row {
                        @for (title, axes, name) in VIEWS {
                            (view(region, plan.outside_margin_mm, title, axes, name))
                        }
                    }
                }
            }
        }
    }
}

/// A criterion value for the table.
fn criterion(v: Option<f64>) -> String {
    v.map_or("singular".to_string(), |v| format!("{v:.3}"))
}

/// How many points of a role (and held-out set) a region has.
fn count(region: &RegionPlan, role: &str, set: Option<&str>) -> usize {
    region
        .points
        .iter()
        .filter(|p| p.role == role && p.set == set)
        .count()
}

/// One line about a region: cube, point counts, the calibration points' tilts.
fn region_summary(region: &RegionPlan) -> String {
    let [cx, cy, cz] = region.center_mm;
    let tilts: Vec<f64> = region
        .points
        .iter()
        .filter(|p| p.role == "calibration")
        .map(|p| p.tilt_deg)
        .collect();
    let lo = tilts.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = tilts.iter().copied().fold(0.0, f64::max);
    format!(
        "{:.0} mm cube centred at ({cx:.0}, {cy:.0}, {cz:.0}) mm; {} calibration points, tool \
         tilted {lo:.1}–{hi:.1}° from the nominal axis; held-out: {} at the nominal orientation, \
         {} across orientations, {} outside the cube; {} validation targets",
        region.side_mm,
        tilts.len(),
        count(region, "held-out", Some("at_orientation")),
        count(region, "held-out", Some("across_orientations")),
        count(region, "held-out", Some("outside")),
        count(region, "validation", None),
    )
}

fn design_table(plan: &PlanReport) -> Markup {
    html! {
        table.design {
            tr {
                th { "region" } th.num { "calibration points" } th.num { "candidates" }
                th.num { "dimension" }
                th.num { (Text(&plan.criterion)) ": chosen" } th.num { "nominal orientation" }
                th.num { "random orientations" }
            }
            @for r in &plan.regions {
                @let calibration = count(r, "calibration", None);
                @if let Some(d) = &r.design {
                    tr data-region=(Text(&r.name)) data-candidates=(d.candidates)
                        data-dimension=(d.dimension) data-chosen=[d.chosen]
                        data-nominal=[d.nominal] data-random=[d.random] {
                        td { (Text(&r.name)) } td.num { (calibration) } td.num { (d.candidates) }
                        td.num { (d.dimension) } td.num { (criterion(d.chosen)) }
                        td.num {
                            @if d.nominal_feasible { (criterion(d.nominal)) } @else { "not feasible" }
                        }
                        td.num { (criterion(d.random)) }
                    }
                } @else {
                    tr data-region=(Text(&r.name)) {
                        td { (Text(&r.name)) } td.num { (calibration) }
                        td.num colspan="5" { "fixed orientation" }
                    }
                }
            }
        }
    }
}

/// A marker for `point` at (`x`, `y`) (px).
fn marker(point: &PlanPoint, x: f64, y: f64) -> Markup {
    match (point.role, point.set) {
        ("calibration", _) => html! {
            circle cx=(Px(x)) cy=(Px(y)) r="3.5" fill=(PLAN_COLOURS[0]) {}
        },
        ("held-out", Some("at_orientation")) => html! {
            circle cx=(Px(x)) cy=(Px(y)) r="3.5" fill="#fff" stroke=(PLAN_COLOURS[1])
                stroke-width="1.5" {}
        },
        ("held-out", Some("outside")) => html! {
            rect x=(Px(x - 3.2)) y=(Px(y - 3.2)) width="6.4" height="6.4" fill="#fff"
                stroke=(PLAN_COLOURS[1]) stroke-width="1.5" {}
        },
        ("held-out", _) => html! {
            polygon points=(format!("{x:.1},{:.1} {:.1},{:.1} {:.1},{:.1}", y - 4.2, x - 3.8, y + 2.8, x + 3.8, y + 2.8))
                fill="#fff" stroke=(PLAN_COLOURS[1]) stroke-width="1.5" {}
        },
        _ => html! {
            (svg::line(x - 3.0, y - 3.0, x + 3.0, y + 3.0, PLAN_COLOURS[2], Some("1.6")))
            (svg::line(x - 3.0, y + 3.0, x + 3.0, y - 3.0, PLAN_COLOURS[2], Some("1.6")))
        },
    }
}

/// The markers' legend, drawn as in the views.
fn legend() -> Markup {
    let item = |role: &'static str, set: Option<&'static str>| PlanPoint {
        index: None,
        role,
        set,
        position_mm: [0.0; 3],
        orientation_deg: [0.0; 3],
        tool_axis: [0.0; 3],
        tilt_deg: 0.0,
    };
    let items = [
        (item("calibration", None), "calibration point and its tool"),
        (
            item("held-out", Some("at_orientation")),
            "held-out, nominal orientation",
        ),
        (
            item("held-out", Some("across_orientations")),
            "held-out, across orientations",
        ),
        (
            item("held-out", Some("outside")),
            "held-out, outside the cube",
        ),
        (item("validation", None), "validation target"),
    ];
    let xs = items.iter().scan(18.0, |x, (_, label)| {
        let here = *x;
        *x += 40.0 + 7.2 * label.chars().count() as f64;
        Some(here)
    });
    let content = html! {
        @for ((point, label), x) in items.iter().zip(xs) {
            @if point.role == "calibration" {
                (svg::line(x + 6.0, 15.0, x + 6.0 - 0.3 * TOOL_PX, 15.0 - 0.3 * TOOL_PX,
                    PLAN_COLOURS[0], Some("1.6")))
            }
            (marker(point, x + 6.0, 15.0))
            text.legend x=(Px(x + 16.0)) y="20" { (label) }
        }
    };
    svg::chart("plan-legend", "Plan view markers", 1180.0, 30.0, content)
}

/// One view of a region: the cube's outline (and, with outside points, the cube grown by
/// `margin` mm), every point, and each calibration point's tool axis drawn [`TOOL_PX`] long in
/// 3-D, projected.
fn view(region: &RegionPlan, margin: f64, title: &str, axes: [usize; 2], name: &str) -> Markup {
    const AXIS: [&str; 3] = ["x", "y", "z"];
    let (width, height) = (580.0, 480.0);
    let (left, right, top, bottom) = (64.0, 14.0, 30.0, 46.0);
    let (plot_w, plot_h) = (width - left - right, height - top - bottom);
    let h = region.side_mm / 2.0;
    let cube = |k: usize| {
        let c = region.center_mm[axes[k]];
        [c - h, c + h]
    };
    let outside = region.points.iter().any(|p| p.set == Some("outside"));
    let grow = if outside { margin } else { 0.0 };
    let mut lo = [cube(0)[0] - grow, cube(1)[0] - grow];
    let mut hi = [cube(0)[1] + grow, cube(1)[1] + grow];
    for p in &region.points {
        for k in 0..2 {
            lo[k] = lo[k].min(p.position_mm[axes[k]]);
            hi[k] = hi[k].max(p.position_mm[axes[k]]);
        }
    }
    let pad = 0.08 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let (lo, hi) = (lo.map(|v| v - pad), hi.map(|v| v + pad));
    let k = (plot_w / (hi[0] - lo[0])).min(plot_h / (hi[1] - lo[1]));
    // Pixel position of the view's mm origin; one scale for both axes.
    let ox = left + (plot_w - (hi[0] - lo[0]) * k) / 2.0 - lo[0] * k;
    let oy = top + (plot_h - (hi[1] - lo[1]) * k) / 2.0 + hi[1] * k;
    let sx = |v: f64| ox + v * k;
    let sy = |v: f64| oy - v * k;
    let step = svg::nice_step((hi[0] - lo[0]).max(hi[1] - lo[1]), 6.0);
    let first = |v: f64| (v / step).ceil() * step;
    let outline = |grow: f64, stroke: &str, dash: &str| {
        let ([x0, x1], [y0, y1]) = (cube(0), cube(1));
        html! {
            rect x=(Px(sx(x0 - grow))) y=(Px(sy(y1 + grow))) width=(Px((x1 - x0 + 2.0 * grow) * k))
                height=(Px((y1 - y0 + 2.0 * grow) * k)) fill="none" stroke=(stroke)
                stroke-dasharray=(dash) {}
        }
    };
    let triple = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
    // Calibration points last, so their tool axes are drawn over the other markers.
    let order = region
        .points
        .iter()
        .filter(|p| p.role != "calibration")
        .chain(region.points.iter().filter(|p| p.role == "calibration"));
    let content = html! {
        text.legend x=(left) y="18" { (Text(&region.name)) ": " (title) }
        rect x=(Px(sx(lo[0]))) y=(Px(sy(hi[1]))) width=(Px((hi[0] - lo[0]) * k))
            height=(Px((hi[1] - lo[1]) * k)) fill="#fafafa" stroke="#888" {}
        @for v in svg::steps(first(lo[0]), hi[0], step) {
            (svg::line(sx(v), sy(lo[1]), sx(v), sy(hi[1]), "#e4e4e4", None))
            text.tick x=(Px(sx(v))) y=(Px(sy(lo[1]) + 16.0)) text-anchor="middle" {
                (svg::tick_label(v, step))
            }
        }
        @for v in svg::steps(first(lo[1]), hi[1], step) {
            (svg::line(sx(lo[0]), sy(v), sx(hi[0]), sy(v), "#e4e4e4", None))
            text.tick x=(Px(sx(lo[0]) - 5.0)) y=(Px(sy(v) + 4.0)) text-anchor="end" {
                (svg::tick_label(v, step))
            }
        }
        text.axis x=(Px(left + plot_w / 2.0)) y=(height - 8.0) text-anchor="middle" {
            (AXIS[axes[0]]) " (mm)"
        }
        (svg::y_title(14.0, top + plot_h / 2.0, &format!("{} (mm)", AXIS[axes[1]])))
        @if outside {
            (outline(margin, "#bbb", "2 3"))
        }
        (outline(0.0, "#555", "6 3"))
        @for p in order {
            @let (x, y) = (sx(p.position_mm[axes[0]]), sy(p.position_mm[axes[1]]));
            @let [ax, ay, az] = p.tool_axis;
            g.plan-point data-role=(p.role) data-set=[p.set] data-index=[p.index]
                data-position=(triple(p.position_mm)) data-orientation=(triple(p.orientation_deg))
                data-tool-axis=(triple(p.tool_axis)) {
                title {
                    (p.role) @if let Some(i) = p.index { " " (i) }
                    (format_args!(
                        ": ({:.1}, {:.1}, {:.1}) mm; tool axis ({ax:.3}, {ay:.3}, {az:.3}), \
                         tilted {:.1}° from the nominal",
                        p.position_mm[0], p.position_mm[1], p.position_mm[2], p.tilt_deg
                    ))
                }
                @if p.role == "calibration" {
                    // From the TCP back along the tool (−axis), towards the flange.
                    (svg::line(x, y, x - p.tool_axis[axes[0]] * TOOL_PX,
                        y + p.tool_axis[axes[1]] * TOOL_PX, PLAN_COLOURS[0], Some("1.6")))
                }
                (marker(p, x, y))
            }
        }
    };
    html! {
        svg class="chart plan-view" role="img" viewBox={ "0 0 " (width) " " (height) }
            width=(width) height=(height) data-view=(name)
            data-axes={ (axes[0]) " " (axes[1]) } data-px-per-mm=(k)
            data-origin-px={ (ox) " " (oy) } data-tool-px=(TOOL_PX) {
            title { (Text(&region.name)) ": " (title) }
            (content)
        }
    }
}
