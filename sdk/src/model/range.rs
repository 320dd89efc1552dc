//! `[calibrated_range]`: the joint ranges and the TCP box of the points a model was calibrated
//! on. Inside them the model interpolates what it was fitted to; outside it extrapolates, and
//! the weakly determined directions of a fit can cost millimetres there.

use std::fmt;

use nalgebra::Point3;
use serde::Serialize;

use crate::kinematics::JointKind;

/// How far (file units: deg, mm) a value may lie beyond the range and still count as inside,
/// so that a point at an end of the range stays inside after a round trip through a file.
const TOLERANCE: f64 = 1e-6;

/// Steps per file unit the ends of a range are rounded outwards to (1e-6 deg, 1e-6 mm), so
/// that the file shows `44.288`, not the `44.288000000000004` of a degree round trip.
const STEPS: f64 = 1e6;

/// `v` rounded down to a step, values within 1e-10 of a step taken as on it.
fn down(v: f64) -> f64 {
    (v * STEPS + 1e-4).floor() / STEPS
}

/// `v` rounded up to a step, likewise.
fn up(v: f64) -> f64 {
    (v * STEPS - 1e-4).ceil() / STEPS
}

/// Where a calibration's data lie, as written in the file (deg, mm).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibratedRange {
    /// Per model joint, its lowest and highest value over the points (deg; mm for a prismatic
    /// joint).
    pub joints: Vec<[f64; 2]>,
    /// Lowest x, y, z of the measured TCP positions in the controller's base frame (mm).
    pub tcp_min: [f64; 3],
    /// Highest x, y, z of them (mm).
    pub tcp_max: [f64; 3],
}

/// One way a point lies outside a [`CalibratedRange`].
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum RangeExcess {
    /// A model joint outside its range (deg; mm for a prismatic joint).
    Joint {
        /// The joint, from 1.
        joint: usize,
        /// Its value (deg or mm).
        value: f64,
        /// The calibrated range (deg or mm).
        range: [f64; 2],
        /// `deg` or `mm`.
        unit: &'static str,
    },
    /// A TCP coordinate outside the box (controller's base frame, mm).
    Tcp {
        /// `x`, `y` or `z`.
        axis: char,
        /// Its value (mm).
        value: f64,
        /// The calibrated range (mm).
        range: [f64; 2],
    },
}

impl fmt::Display for RangeExcess {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RangeExcess::Joint {
                joint,
                value,
                range: [lo, hi],
                unit,
            } => write!(
                f,
                "model joint {joint} = {value:.3} {unit} outside [{lo:.3}, {hi:.3}]"
            ),
            RangeExcess::Tcp {
                axis,
                value,
                range: [lo, hi],
            } => write!(f, "TCP {axis} = {value:.1} mm outside [{lo:.1}, {hi:.1}]"),
        }
    }
}

/// A joint value in internal units (rad, mm) in file units (deg, mm), and its unit.
fn file_value(kind: JointKind, q: f64) -> (f64, &'static str) {
    match kind {
        JointKind::Revolute => (q.to_degrees(), "deg"),
        JointKind::Prismatic => (q, "mm"),
    }
}

impl CalibratedRange {
    /// The range of a set of points: their model joints (internal units, rad / mm, one vector
    /// per point, `kinds.len()` values each) and their TCP positions in the controller's base
    /// frame (mm), each end rounded outwards to 1e-6 deg or mm. `None` without points.
    pub fn of<'a>(
        kinds: &[JointKind],
        joints: impl IntoIterator<Item = &'a [f64]>,
        tcp: impl IntoIterator<Item = Point3<f64>>,
    ) -> Option<CalibratedRange> {
        let mut ranges: Option<Vec<[f64; 2]>> = None;
        for q in joints {
            let values = q.iter().zip(kinds).map(|(&v, &k)| file_value(k, v).0);
            match &mut ranges {
                None => ranges = Some(values.map(|v| [v, v]).collect()),
                Some(r) => {
                    for (r, v) in r.iter_mut().zip(values) {
                        *r = [r[0].min(v), r[1].max(v)];
                    }
                }
            }
        }
        let mut tcp = tcp.into_iter();
        let first = tcp.next()?;
        let (mut lo, mut hi) = (first, first);
        for p in tcp {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        Some(CalibratedRange {
            joints: ranges?.into_iter().map(|[l, h]| [down(l), up(h)]).collect(),
            tcp_min: lo.coords.map(down).into(),
            tcp_max: hi.coords.map(up).into(),
        })
    }

    /// Every way a point lies outside the range: its model joints (internal units) when
    /// given, each outside its range, then its TCP position (controller's base frame, mm)
    /// when given, each coordinate outside the box. Empty when the point is inside.
    pub fn excesses(
        &self,
        kinds: &[JointKind],
        joints: Option<&[f64]>,
        tcp: Option<&Point3<f64>>,
    ) -> Vec<RangeExcess> {
        let outside = |v: f64, [lo, hi]: [f64; 2]| !(v >= lo - TOLERANCE && v <= hi + TOLERANCE);
        let mut found = Vec::new();
        for (i, ((&q, &kind), &range)) in joints
            .unwrap_or(&[])
            .iter()
            .zip(kinds)
            .zip(&self.joints)
            .enumerate()
        {
            let (value, unit) = file_value(kind, q);
            if outside(value, range) {
                found.push(RangeExcess::Joint {
                    joint: i + 1,
                    value,
                    range,
                    unit,
                });
            }
        }
        if let Some(p) = tcp {
            for (axis, (v, (lo, hi))) in ['x', 'y', 'z']
                .into_iter()
                .zip(p.iter().zip(self.tcp_min.iter().zip(&self.tcp_max)))
            {
                if outside(*v, [*lo, *hi]) {
                    found.push(RangeExcess::Tcp {
                        axis,
                        value: *v,
                        range: [*lo, *hi],
                    });
                }
            }
        }
        found
    }
}

/// The excesses of one point as one line of text: `model joint 2 = … outside […]; TCP x = …`.
pub fn describe_excesses(excesses: &[RangeExcess]) -> String {
    excesses
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
