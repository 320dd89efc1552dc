//! The report page's held-out blocks: per region, Eq. 8 before and after calibration on the
//! held-out points at the nominal orientation, across orientations and outside the cube.

use maud::{Markup, html};

use super::svg::{self, BarGroup, Text};
use super::{BR, mean_sd};
use crate::report::plan::PlanReport;
use crate::report::{HeldOutResult, RegionResult};

/// One region's three held-out blocks (`None`: the plan had no points of that set).
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOutBlocks {
    /// Region name.
    pub region: String,
    /// Inside the cube at the nominal (calibration) orientation.
    pub at_orientation: Option<HeldOutResult>,
    /// Inside the cube at random orientations within the spread.
    pub across_orientations: Option<HeldOutResult>,
    /// Outside the cube, at random orientations within the spread.
    pub outside: Option<HeldOutResult>,
}

impl From<&RegionResult> for HeldOutBlocks {
    fn from(r: &RegionResult) -> Self {
        HeldOutBlocks {
            region: r.name.clone(),
            at_orientation: r.at_orientation,
            across_orientations: r.across_orientations,
            outside: r.outside,
        }
    }
}

impl HeldOutBlocks {
    /// The blocks with their `report.json` names, in the page's order.
    fn sets(&self) -> [(&'static str, Option<HeldOutResult>); 3] {
        [
            ("at_orientation", self.at_orientation),
            ("across_orientations", self.across_orientations),
            ("outside", self.outside),
        ]
    }
}

/// Short names of the sets (chart legend), in [`HeldOutBlocks::sets`] order.
const SERIES: [&str; 3] = [
    "nominal orientation",
    "across orientations",
    "outside the cube",
];

/// The section: a chart of the calibrated model's error per set and the before/after table;
/// nothing when no region has a held-out block.
pub fn section(blocks: &[HeldOutBlocks], plan: Option<&PlanReport>) -> Markup {
    if blocks
        .iter()
        .all(|b| b.sets().iter().all(|(_, s)| s.is_none()))
    {
        return html! {};
    }
    let describe = |set: &str| match (set, plan) {
        ("at_orientation", _) => "at the nominal orientation".to_string(),
        ("across_orientations", Some(p)) => format!(
            "across orientations (≤ {}°, ±{}°)",
            p.orientation_spread_deg, p.spread_turn_deg
        ),
        ("across_orientations", None) => "across orientations".to_string(),
        (_, Some(p)) => format!("outside the cube (≤ {} mm)", p.outside_margin_mm),
        _ => "outside the cube".to_string(),
    };
    let groups: Vec<BarGroup> = blocks
        .iter()
        .map(|b| BarGroup {
            name: b.region.clone(),
            values: b.sets().iter().map(|(_, s)| s.map(|s| s.after)).collect(),
        })
        .collect();
    let chart = svg::bar_chart(
        "After calibration: mean error Ē ± σ per held-out set",
        &SERIES,
        &groups,
    );
    html! {
        section id="held-out" {
            h2 { "Held-out points: at the nominal orientation, across orientations, outside the cube" }
            p.note {
                "Each region's model evaluated (Eq. 8) on three sets of points it was not \
                 calibrated on. A model that holds only at the orientation it was calibrated at \
                 is good in the first set and poor in the second; the third shows how it \
                 extrapolates beyond the cube. Inside the cube: random positions; orientations: \
                 tilt of the tool axis from the nominal one and turn about it. \u{201c}Before\u{201d}: \
                 the nominal model with its base fitted once for the whole cell."
            }
            div.row {
                (chart)
                table.held-out {
                    tr {
                        th { "region" } th { "held-out set" } th.num { "points" }
                        th.num { "before calibration" (BR) "Ē ± σ" }
                        th.num { "after calibration" (BR) "Ē ± σ" }
                    }
                    @for b in blocks {
                        @let present: Vec<(&str, HeldOutResult)> =
                            b.sets().into_iter().filter_map(|(k, s)| s.map(|s| (k, s))).collect();
                        @for (i, (set, s)) in present.iter().enumerate() {
                            tr data-region=(Text(&b.region)) data-set=(set) data-points=(s.points)
                                data-before-mean=(s.before.mean) data-before-std-dev=(s.before.std_dev)
                                data-after-mean=(s.after.mean) data-after-std-dev=(s.after.std_dev) {
                                @if i == 0 {
                                    td rowspan=(present.len()) { (Text(&b.region)) }
                                }
                                td { (describe(set)) }
                                td.num { (s.points) }
                                td.num { (mean_sd(&s.before)) }
                                td.num { (mean_sd(&s.after)) }
                            }
                        }
                    }
                }
            }
        }
    }
}
