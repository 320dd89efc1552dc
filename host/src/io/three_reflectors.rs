//! Laser-tracker files of a tool carrying three reflectors (SMRs in a nest): per pose, the
//! three reflector positions in the tracker frame, then the joint values the controller
//! reported.
//!
//! Layout: one pose per line, 21 numbers separated by spaces or tabs, no header (lines
//! starting with `#` and blank lines are skipped): fields 1–9 `N1 x y z`, `N2 x y z`,
//! `N3 x y z` (mm, tracker frame), fields 10–15 six fields whose meaning the layout does not
//! state (zero in the published files; anything else is refused rather than dropped), fields
//! 16–21 `J1 … J6` (controller joints, deg).
//!
//! Each pose becomes one row of a measurement file ([`to_measurements`]): either the frame of
//! the three reflectors (origin N2, x axis towards N1, N3 in the xy plane) as position and
//! orientation, or one reflector's position alone.

use std::path::Path;

use anyhow::bail;
use nalgebra::{Point3, Vector3};
use robcal_sdk::kinematics::{ThreePointFrame, fixed_xyz_from_rotation};

use super::limits::{MAX_ANGLE_DEG, MAX_LENGTH_MM, read_text};
use super::{MeasuredPoint, MeasurementSet};

/// Fields per line.
pub const FIELDS: usize = 21;
/// Joints per pose (fields 16–21).
pub const JOINTS: usize = 6;
/// The reflectors' names, in field order.
pub const REFLECTORS: [&str; 3] = ["N1", "N2", "N3"];

/// One pose of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReflectorPose {
    /// Line in the file (1-based).
    pub line: u64,
    /// N1, N2, N3 in the tracker frame (mm).
    pub reflectors: [Point3<f64>; 3],
    /// Controller joints J1..J6 (deg).
    pub joints: [f64; JOINTS],
}

/// What each pose becomes in the measurement file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseRow {
    /// The reflectors' frame: position N2, orientation (N2→N1 the x axis, N3 in the xy plane).
    Frame,
    /// The position of one reflector (0 = N1, 1 = N2, 2 = N3), no orientation.
    Reflector(usize),
}

/// Name and unit of a field (0-based).
fn field_name(field: usize) -> (String, &'static str) {
    match field {
        0..9 => (
            format!("{} {}", REFLECTORS[field / 3], ["x", "y", "z"][field % 3]),
            "mm",
        ),
        9..15 => (format!("unused field {}", field - 8), "zero"),
        _ => (format!("J{}", field - 14), "deg"),
    }
}

/// Reads a three-reflector file.
pub fn read(path: &Path) -> anyhow::Result<Vec<ReflectorPose>> {
    parse(
        &read_text(path, "three-reflector file")?,
        &path.display().to_string(),
    )
}

/// Parses a three-reflector file's text; `source` names it in errors (`source:line:field`).
pub fn parse(text: &str, source: &str) -> anyhow::Result<Vec<ReflectorPose>> {
    let mut poses = Vec::new();
    for (index, content) in text.lines().enumerate() {
        let line = index as u64 + 1;
        let content = content.trim();
        if content.is_empty() || content.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = content.split_whitespace().collect();
        if fields.len() != FIELDS {
            bail!(
                "{source}:{line}: {} fields, expected {FIELDS}: N1 x y z, N2 x y z, N3 x y z (mm), six zero fields, J1 … J6 (deg), separated by spaces",
                fields.len()
            );
        }
        let mut values = [0.0; FIELDS];
        for (k, text) in fields.iter().enumerate() {
            let (name, unit) = field_name(k);
            let at = format!("{source}:{line}:{}", k + 1);
            let v: f64 = text.parse().map_err(|_| {
                anyhow::anyhow!("{at}: `{name}` is `{text}`, expected a number ({unit})")
            })?;
            let max = if k >= 15 {
                MAX_ANGLE_DEG
            } else {
                MAX_LENGTH_MM
            };
            if !v.is_finite() || v.abs() > max {
                bail!("{at}: `{name}` is `{text}`, expected a number in [-{max}, {max}] ({unit})");
            }
            if (9..15).contains(&k) && v != 0.0 {
                bail!(
                    "{at}: `{name}` is `{text}`, expected 0: fields 10–15 are zero in the published layout and their meaning is not stated, so a value there is refused rather than dropped"
                );
            }
            values[k] = v;
        }
        let point = |i: usize| Point3::new(values[3 * i], values[3 * i + 1], values[3 * i + 2]);
        let mut joints = [0.0; JOINTS];
        joints.copy_from_slice(&values[15..]);
        poses.push(ReflectorPose {
            line,
            reflectors: [point(0), point(1), point(2)],
            joints,
        });
    }
    if poses.is_empty() {
        bail!("{source}: no poses (expected lines of {FIELDS} numbers)");
    }
    Ok(poses)
}

/// The frame of a pose's reflectors: origin N2, x axis towards N1, N3 in the xy plane.
pub fn frame(pose: &ReflectorPose, source: &str) -> anyhow::Result<ThreePointFrame> {
    let [n1, n2, n3] = pose.reflectors;
    ThreePointFrame::new(n2, n1, n3).map_err(|e| {
        anyhow::anyhow!(
            "{source}:{}: N2 (origin), N1 (x axis), N3 (xy plane): {e}",
            pose.line
        )
    })
}

/// The measurement file of `poses`: one row per pose as `row` says, joints `q1..q6` = J1..J6.
/// With `sigma_mm` (the tracker's σ per coordinate, mm) every row states `sx,sy,sz` and, for
/// frames, `srot`: the RMS over the three axes of the frame rotation's σ
/// ([`ThreePointFrame::rotation_sigma`]), deg.
pub fn to_measurements(
    poses: &[ReflectorPose],
    row: PoseRow,
    sigma_mm: Option<f64>,
    source: &str,
) -> anyhow::Result<MeasurementSet> {
    let points = poses
        .iter()
        .map(|pose| {
            let (position, orientation, rotation_sigma) = match row {
                PoseRow::Frame => {
                    let f = frame(pose, source)?;
                    let angles = fixed_xyz_from_rotation(&f.pose.rotation).map(f64::to_degrees);
                    let srot = sigma_mm.map(|s| {
                        let [a, b, c] = f.rotation_sigma(s);
                        ((a * a + b * b + c * c) / 3.0).sqrt().to_degrees()
                    });
                    (
                        Point3::from(f.pose.translation.vector),
                        Some(Vector3::from(angles)),
                        srot,
                    )
                }
                PoseRow::Reflector(i) => (pose.reflectors[i], None, None),
            };
            Ok(MeasuredPoint {
                joints: pose.joints.to_vec(),
                position,
                region: None,
                session: None,
                controller_tcp: None,
                orientation,
                sigma: sigma_mm.map(Vector3::repeat),
                rotation_sigma,
                line: pose.line,
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(MeasurementSet { points })
}

/// How rigid the nest looked: per pair of reflectors, the spread of their distance over the
/// poses. Its noise estimates the tracker's σ per coordinate, since a distance's variance is
/// about twice a coordinate's.
#[derive(Debug, Clone, PartialEq)]
pub struct NestDistances {
    /// Per pair (N1–N2, N2–N3, N1–N3).
    pub pairs: Vec<PairDistance>,
    /// σ per coordinate (mm) from the pairs' robust spreads: √(mean σ_d² / 2).
    pub sigma_mm: f64,
}

/// The distance of two reflectors over the poses.
#[derive(Debug, Clone, PartialEq)]
pub struct PairDistance {
    /// `N1–N2` etc.
    pub name: String,
    /// Median distance (mm).
    pub median_mm: f64,
    /// Robust σ of the distance: 1.4826 × the median absolute deviation (mm).
    pub sigma_mm: f64,
    /// The largest deviation from the median (mm) and the line where it is.
    pub largest: (f64, u64),
    /// Lines whose distance deviates from the median by more than [`OFF_NEST_SIGMAS`] σ.
    pub off: Vec<(u64, f64)>,
}

/// Deviation (in σ of the pair's distance) beyond which a pose's reflector distance is
/// reported: a reflector measured off its nest, or a point taken on the wrong reflector.
pub const OFF_NEST_SIGMAS: f64 = 5.0;

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

impl NestDistances {
    /// The distances of every pair over `poses`.
    pub fn of(poses: &[ReflectorPose]) -> NestDistances {
        let pairs: Vec<PairDistance> = [(0, 1), (1, 2), (0, 2)]
            .into_iter()
            .map(|(a, b)| {
                let d: Vec<f64> = poses
                    .iter()
                    .map(|p| (p.reflectors[a] - p.reflectors[b]).norm())
                    .collect();
                let median_mm = median(&mut d.clone());
                let mut dev: Vec<f64> = d.iter().map(|v| (v - median_mm).abs()).collect();
                let sigma_mm = 1.4826 * median(&mut dev);
                let (largest, line) = d
                    .iter()
                    .zip(poses)
                    .map(|(v, p)| (v - median_mm, p.line))
                    .max_by(|x, y| x.0.abs().total_cmp(&y.0.abs()))
                    .unwrap_or((0.0, 0));
                let off = d
                    .iter()
                    .zip(poses)
                    .filter(|(v, _)| {
                        sigma_mm > 0.0 && (*v - median_mm).abs() > OFF_NEST_SIGMAS * sigma_mm
                    })
                    .map(|(v, p)| (p.line, v - median_mm))
                    .collect();
                PairDistance {
                    name: format!("{}–{}", REFLECTORS[a], REFLECTORS[b]),
                    median_mm,
                    sigma_mm,
                    largest: (largest, line),
                    off,
                }
            })
            .collect();
        let sigma_mm = (pairs.iter().map(|p| p.sigma_mm * p.sigma_mm).sum::<f64>() / 6.0).sqrt();
        NestDistances { pairs, sigma_mm }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3};
    use robcal_sdk::kinematics::rotation_from_fixed_xyz;

    /// The nest's reflectors in its own frame (mm): N2 at the origin, N1 on x, N3 in xy.
    const NEST: [[f64; 3]; 3] = [[250.0, 0.0, 0.0], [0.0, 0.0, 0.0], [240.0, 250.0, 0.0]];

    /// A line of the layout for the nest placed at `pose`, joints `q`.
    fn line(pose: &Isometry3<f64>, q: [f64; 6], jitter: f64) -> String {
        let mut fields: Vec<String> = Vec::new();
        for (k, [x, y, z]) in NEST.iter().enumerate() {
            let p = pose * Point3::new(*x, *y, *z);
            let e = jitter * [1.0, -1.0, 0.5][k];
            fields.extend([p.x + e, p.y, p.z].map(|v| format!("{v:.18e}")));
        }
        fields.extend(std::iter::repeat_n(
            "0.000000000000000000e+00".to_string(),
            6,
        ));
        fields.extend(q.map(|v| format!("{v:.18e}")));
        fields.join(" ")
    }

    fn pose(i: usize) -> Isometry3<f64> {
        let t = i as f64;
        Isometry3::from_parts(
            Translation3::new(-600.0 + 30.0 * t, -1600.0 - 10.0 * t, 600.0 + 5.0 * t),
            rotation_from_fixed_xyz(0.3 + 0.1 * t, -0.4, 2.0 - 0.2 * t),
        )
    }

    fn file(n: usize) -> String {
        (0..n)
            .map(|i| {
                line(
                    &pose(i),
                    [30.0, 0.0, 0.0, 0.0, -70.0 + 25.0 * i as f64, 0.0],
                    0.0,
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn frames_of_the_layout_are_the_poses_the_nest_was_placed_at() {
        let text = format!("# generated\n{}\n\n", file(4));
        let poses = parse(&text, "n.csv").unwrap();
        assert_eq!(poses.len(), 4);
        assert_eq!(poses[0].line, 2);
        assert_eq!(poses[3].joints, [30.0, 0.0, 0.0, 0.0, 5.0, 0.0]);
        let set = to_measurements(&poses, PoseRow::Frame, None, "n.csv").unwrap();
        for (i, p) in set.points.iter().enumerate() {
            let truth = pose(i);
            assert!((p.position - Point3::from(truth.translation.vector)).norm() < 1e-9);
            let o = p.orientation.unwrap().map(f64::to_radians);
            let r = rotation_from_fixed_xyz(o.x, o.y, o.z);
            assert!(r.angle_to(&truth.rotation) < 1e-12);
            assert_eq!((p.sigma, p.rotation_sigma), (None, None));
            assert_eq!(p.line, i as u64 + 2);
        }
        let n1 = to_measurements(&poses, PoseRow::Reflector(0), None, "n.csv").unwrap();
        assert_eq!(
            n1.points[1].position,
            pose(1) * Point3::new(250.0, 0.0, 0.0)
        );
        assert!(n1.points[1].orientation.is_none());
    }

    #[test]
    fn a_stated_sigma_gives_every_row_its_position_and_rotation_sigma() {
        let poses = parse(&file(2), "n.csv").unwrap();
        let set = to_measurements(&poses, PoseRow::Frame, Some(0.02), "n.csv").unwrap();
        let p = &set.points[0];
        assert_eq!(p.sigma, Some(Vector3::repeat(0.02)));
        // √2·σ/250 about y and z; about x N3's lever 250 mm, less the x axis's tilt (N3 at x 240).
        let srot = p.rotation_sigma.unwrap().to_radians();
        let k: f64 = 240.0 / 250.0;
        let about_x = 0.02 * (1.0 + k * k + (1.0 - k).powi(2)).sqrt() / 250.0;
        let about_yz = 0.02 * 2f64.sqrt() / 250.0;
        let rms = ((about_x * about_x + 2.0 * about_yz * about_yz) / 3.0).sqrt();
        assert!((srot - rms).abs() < 1e-12 * rms, "{srot} vs {rms}");
        let mut csv = Vec::new();
        set.to_writer(&mut csv).unwrap();
        let header = String::from_utf8(csv).unwrap();
        assert!(
            header.starts_with("q1,q2,q3,q4,q5,q6,x,y,z,rx,ry,rz,sx,sy,sz,srot\n"),
            "{header}"
        );
    }

    #[test]
    fn a_written_file_reads_back_as_a_measurement_file() {
        let poses = parse(&file(3), "n.csv").unwrap();
        let set = to_measurements(&poses, PoseRow::Frame, Some(0.03), "n.csv").unwrap();
        let mut csv = Vec::new();
        set.to_writer(&mut csv).unwrap();
        let back = MeasurementSet::from_reader(csv.as_slice(), "poses.csv", 6).unwrap();
        assert_eq!(back.points.len(), 3);
        for (a, b) in back.points.iter().zip(&set.points) {
            assert!((a.position - b.position).norm() < 1e-8);
            assert!((a.orientation.unwrap() - b.orientation.unwrap()).norm() < 1e-8);
            assert_eq!(a.joints, b.joints);
        }
    }

    fn error(text: &str) -> String {
        parse(text, "n.csv").unwrap_err().to_string()
    }

    #[test]
    fn malformed_lines_are_refused_by_file_line_and_field() {
        let good = line(&pose(0), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 0.0);
        let mut fields: Vec<String> = good.split(' ').map(String::from).collect();
        // Too few fields.
        let short = fields[..20].join(" ");
        let e = error(&format!("{good}\n{short}\n"));
        assert!(
            e.starts_with("n.csv:2: 20 fields, expected 21: N1 x y z"),
            "{e}"
        );
        // A word among the numbers: named by field and reflector coordinate.
        fields[4] = "abc".into();
        let e = error(&format!("{good}\n\n{}\n", fields.join(" ")));
        assert_eq!(e, "n.csv:3:5: `N2 y` is `abc`, expected a number (mm)");
        // A joint out of range, and NaN; a value in the unused fields is not dropped silently.
        let with = |k: usize, v: &str| -> String {
            let mut f: Vec<&str> = good.split(' ').collect();
            f[k] = v;
            error(&f.join(" "))
        };
        let e = with(17, "1e9");
        assert!(
            e.starts_with("n.csv:1:18: `J3` is `1e9`, expected a number in ["),
            "{e}"
        );
        assert!(with(17, "NaN").starts_with("n.csv:1:18: `J3` is `NaN`"));
        let e = with(11, "12.5");
        assert!(
            e.starts_with("n.csv:1:12: `unused field 3` is `12.5`, expected 0"),
            "{e}"
        );
        // Comma-separated is another layout.
        let e = error(&good.replace(' ', ","));
        assert!(e.starts_with("n.csv:1: 1 fields, expected 21"), "{e}");
        // Nothing but comments.
        assert_eq!(
            error("# none\n\n"),
            "n.csv: no poses (expected lines of 21 numbers)"
        );
    }

    #[test]
    fn reflectors_that_define_no_frame_are_refused_by_line() {
        let good = line(&pose(0), [0.0; 6], 0.0);
        let mut f: Vec<String> = good.split(' ').map(String::from).collect();
        // N3 on the line N2→N1: N3 := N2 + 2·(N1 − N2).
        for axis in 0..3 {
            let n1: f64 = f[axis].parse().unwrap();
            let n2: f64 = f[3 + axis].parse().unwrap();
            f[6 + axis] = format!("{}", n2 + 2.0 * (n1 - n2));
        }
        let poses = parse(&format!("{good}\n{}", f.join(" ")), "n.csv").unwrap();
        let e = to_measurements(&poses, PoseRow::Frame, None, "n.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("n.csv:2: N2 (origin), N1 (x axis), N3 (xy plane)"),
            "{e}"
        );
        assert!(e.contains("from the x axis"), "{e}");
        // Positions alone need no frame.
        assert!(to_measurements(&poses, PoseRow::Reflector(2), None, "n.csv").is_ok());
    }

    #[test]
    fn nest_distances_estimate_the_noise_and_name_a_reflector_off_its_nest() {
        let mut lines: Vec<String> = (0..9)
            .map(|i| line(&pose(i), [0.0; 6], 0.01 * [1.0, -1.0][i % 2]))
            .collect();
        lines.push(line(&pose(9), [0.0; 6], 0.8));
        let poses = parse(&lines.join("\n"), "n.csv").unwrap();
        let nest = NestDistances::of(&poses);
        assert_eq!(nest.pairs[0].name, "N1–N2");
        assert!((nest.pairs[0].median_mm - 250.0).abs() < 0.05);
        let n1n2 = &nest.pairs[0];
        assert_eq!(n1n2.largest.1, 10);
        assert!(n1n2.off.iter().any(|(l, _)| *l == 10), "{n1n2:?}");
        assert!(n1n2.off.iter().all(|(l, _)| *l == 10), "{n1n2:?}");
        assert!(
            nest.sigma_mm > 0.0 && nest.sigma_mm < 0.05,
            "{}",
            nest.sigma_mm
        );
    }
}
