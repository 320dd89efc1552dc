//! Measurement files: CSV with a header, one acquired point per row.
//!
//! Columns: `q1..qN` (controller joint values, deg; mm for a prismatic joint), `x,y,z` (TCP
//! measured in the device frame, mm); optional `region` and `session` (text: the calibration
//! region, and the measuring session — a day, a setup — the point was taken in), `tcp_x,tcp_y,tcp_z`
//! (controller-reported TCP, mm), `rx,ry,rz` (measured orientation, deg, fixed-axis XYZ) and
//! `sx,sy,sz` (the point's measurement σ per axis, mm, positive) and `srot` (the point's
//! orientation σ, deg per axis, positive; only with `rx,ry,rz`).
//! Any other column is an error: a typo'd header must not silently drop data.

use std::io::{Read, Write};
use std::path::Path;

use anyhow::{Context, bail};
use nalgebra::{Point3, Vector3};

use super::csv::{CsvTable, FieldError, Row};
use super::limits::{MAX_ANGLE_DEG, MAX_LENGTH_MM};

/// One measured point.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredPoint {
    /// Controller joint values as in the file (deg, or mm for prismatic joints).
    pub joints: Vec<f64>,
    /// Measured TCP position in the device frame (mm).
    pub position: Point3<f64>,
    /// The calibration region the point belongs to, if any.
    pub region: Option<String>,
    /// The measuring session (a day, a setup) the point was taken in, if the file says.
    pub session: Option<String>,
    /// The TCP position the controller reported (mm, controller base frame).
    pub controller_tcp: Option<Point3<f64>>,
    /// Measured orientation (deg, fixed-axis XYZ: R = Rz·Ry·Rx).
    pub orientation: Option<Vector3<f64>>,
    /// Measurement σ per axis (mm), when the file gives one.
    pub sigma: Option<Vector3<f64>>,
    /// Orientation measurement σ per axis (deg), when the file gives one.
    pub rotation_sigma: Option<f64>,
    /// Line of the row in the file (1 is the header); 0 when not read from a file.
    pub line: u64,
}

/// A measurement file in memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeasurementSet {
    /// The points, in file order.
    pub points: Vec<MeasuredPoint>,
}

/// Column layout found in a header.
struct Columns {
    joints: Vec<usize>,
    xyz: [usize; 3],
    region: Option<usize>,
    session: Option<usize>,
    tcp: Option<[usize; 3]>,
    rpy: Option<[usize; 3]>,
    sigma: Option<[usize; 3]>,
    srot: Option<usize>,
}

impl MeasurementSet {
    /// Reads a measurement file; `joint_count` is the robot's number of joints.
    pub fn read(path: &Path, joint_count: usize) -> anyhow::Result<Self> {
        Self::from_table(
            &CsvTable::read_well_formed(path, "measurement file")?,
            joint_count,
        )
    }

    /// Reads CSV from any reader; `source` names it in errors.
    pub fn from_reader(
        reader: impl Read,
        source: &str,
        joint_count: usize,
    ) -> anyhow::Result<Self> {
        Self::from_table(
            &CsvTable::from_reader(reader, source)?.well_formed()?,
            joint_count,
        )
    }

    fn from_table(table: &CsvTable, joint_count: usize) -> anyhow::Result<Self> {
        let columns = Columns::find(table, joint_count)?;
        let points = table
            .rows()
            .map(|row| columns.parse(&row))
            .collect::<anyhow::Result<Vec<_>>>()?;
        if points.is_empty() {
            bail!("{}: no data rows after the header", table.source());
        }
        Ok(MeasurementSet { points })
    }

    /// Writes the set as CSV with the columns this set uses.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let mut file = std::fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        self.to_writer(&mut file)
            .with_context(|| format!("cannot write {}", path.display()))?;
        file.sync_all()
            .with_context(|| format!("cannot sync {}", path.display()))
    }

    /// Writes CSV to any writer.
    pub fn to_writer(&self, writer: impl Write) -> anyhow::Result<()> {
        let n = self.points.first().map_or(0, |p| p.joints.len());
        let has_region = self.points.iter().any(|p| p.region.is_some());
        let has_session = self.points.iter().any(|p| p.session.is_some());
        let has_tcp =
            self.points.iter().all(|p| p.controller_tcp.is_some()) && !self.points.is_empty();
        let has_rpy =
            self.points.iter().all(|p| p.orientation.is_some()) && !self.points.is_empty();
        let has_sigma = self.points.iter().all(|p| p.sigma.is_some()) && !self.points.is_empty();
        let has_srot = has_rpy && self.points.iter().all(|p| p.rotation_sigma.is_some());
        let mut csv = csv::Writer::from_writer(writer);
        let mut header: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
        header.extend(["x", "y", "z"].map(String::from));
        if has_tcp {
            header.extend(["tcp_x", "tcp_y", "tcp_z"].map(String::from));
        }
        if has_rpy {
            header.extend(["rx", "ry", "rz"].map(String::from));
        }
        if has_sigma {
            header.extend(["sx", "sy", "sz"].map(String::from));
        }
        if has_srot {
            header.push("srot".into());
        }
        if has_region {
            header.push("region".into());
        }
        if has_session {
            header.push("session".into());
        }
        csv.write_record(&header)?;
        for p in &self.points {
            let mut row: Vec<String> = p.joints.iter().map(|v| format_number(*v)).collect();
            row.extend(p.position.iter().map(|v| format_number(*v)));
            if let (true, Some(t)) = (has_tcp, p.controller_tcp) {
                row.extend(t.iter().map(|v| format_number(*v)));
            }
            if let (true, Some(o)) = (has_rpy, p.orientation) {
                row.extend(o.iter().map(|v| format_number(*v)));
            }
            if let (true, Some(o)) = (has_sigma, p.sigma) {
                row.extend(o.iter().map(|v| format_number(*v)));
            }
            if let (true, Some(s)) = (has_srot, p.rotation_sigma) {
                row.push(format_number(s));
            }
            if has_region {
                row.push(p.region.clone().unwrap_or_default());
            }
            if has_session {
                row.push(p.session.clone().unwrap_or_default());
            }
            csv.write_record(&row)?;
        }
        csv.flush()?;
        Ok(())
    }

    /// One label per point to leave out together in cross-validation, and what they are: the
    /// `session` column when the file has one, else `region`; `None` when it has neither, or
    /// a point lacks the label.
    pub fn groups(&self) -> Option<(Vec<String>, &'static str)> {
        let all = |f: fn(&MeasuredPoint) -> Option<&String>| -> Option<Vec<String>> {
            self.points.iter().map(|p| f(p).cloned()).collect()
        };
        all(|p| p.session.as_ref())
            .map(|g| (g, "session"))
            .or_else(|| all(|p| p.region.as_ref()).map(|g| (g, "region")))
    }

    /// The distinct regions in order of first appearance (points without one are left out).
    pub fn regions(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for p in &self.points {
            if let Some(r) = &p.region
                && !out.contains(r)
            {
                out.push(r.clone());
            }
        }
        out
    }
}

/// Decimal places written: a resolution of 1e-9 (mm, deg), far below any instrument's.
pub const DECIMALS: usize = 9;

/// Formats a number rounded to [`DECIMALS`] places, without trailing zeros and never as `-0`
/// (`45.00000000000001` → `45`, `-0.0` → `0`).
pub fn format_number(v: f64) -> String {
    let text = format!("{v:.DECIMALS$}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    match text {
        "-0" | "" => "0".to_string(),
        t => t.to_string(),
    }
}

impl Columns {
    fn find(table: &CsvTable, joint_count: usize) -> anyhow::Result<Self> {
        let source = table.source();
        let mut joints = Vec::with_capacity(joint_count);
        for i in 1..=joint_count {
            joints.push(table.require(
                &format!("q{i}"),
                &format!(
                    "the robot has {joint_count} joints, so the header needs q1..q{joint_count}"
                ),
            )?);
        }
        let triple = |names: [&str; 3]| -> anyhow::Result<Option<[usize; 3]>> {
            match names.map(|n| table.column(n)) {
                [Some(a), Some(b), Some(c)] => Ok(Some([a, b, c])),
                [None, None, None] => Ok(None),
                _ => bail!(
                    "{source}:1: columns {} must come together; found only some of them",
                    names.join(", ")
                ),
            }
        };
        let Some(xyz) = triple(["x", "y", "z"])? else {
            bail!("{source}:1: missing columns `x,y,z` (the measured TCP position, mm)");
        };
        let tcp = triple(["tcp_x", "tcp_y", "tcp_z"])?;
        let rpy = triple(["rx", "ry", "rz"])?;
        let sigma = triple(["sx", "sy", "sz"])?;
        let region = table.column("region");
        let session = table.column("session");
        let srot = table.column("srot");
        if let (Some(col), None) = (srot, rpy) {
            return Err(table.header_error(
                col,
                "column `srot` (orientation σ, deg) needs the measured orientation rx, ry, rz",
            ));
        }
        for (col, name) in table.header().iter().enumerate() {
            let known = joints.contains(&col)
                || xyz.contains(&col)
                || region == Some(col)
                || session == Some(col)
                || srot == Some(col)
                || tcp.is_some_and(|t| t.contains(&col))
                || rpy.is_some_and(|t| t.contains(&col))
                || sigma.is_some_and(|t| t.contains(&col));
            if !known {
                let hint = if name.starts_with('q') {
                    format!(" (the robot has {joint_count} joints)")
                } else {
                    String::new()
                };
                return Err(table.header_error(
                    col,
                    &format!(
                        "unknown column `{name}`{hint}; expected q1..q{joint_count}, x, y, z and optionally region, session, tcp_x, tcp_y, tcp_z, rx, ry, rz, sx, sy, sz, srot"
                    ),
                ));
            }
        }
        Ok(Columns {
            joints,
            xyz,
            region,
            session,
            tcp,
            rpy,
            sigma,
            srot,
        })
    }

    fn parse(&self, row: &Row<'_>) -> anyhow::Result<MeasuredPoint> {
        // Joint units are not known here (deg or mm by joint kind): name both.
        let joints = self
            .joints
            .iter()
            .map(|&c| row.number_within(c, "deg, or mm for a prismatic joint", MAX_LENGTH_MM))
            .collect::<Result<Vec<f64>, _>>()?;
        let point = |cols: [usize; 3], unit: &str| -> Result<[f64; 3], FieldError> {
            let max = if unit == "deg" {
                MAX_ANGLE_DEG
            } else {
                MAX_LENGTH_MM
            };
            Ok([
                row.number_within(cols[0], unit, max)?,
                row.number_within(cols[1], unit, max)?,
                row.number_within(cols[2], unit, max)?,
            ])
        };
        let xyz = point(self.xyz, "mm")?;
        let controller_tcp = match self.tcp {
            Some(c) => Some(Point3::from(point(c, "mm")?)),
            None => None,
        };
        let orientation = match self.rpy {
            Some(c) => Some(Vector3::from(point(c, "deg")?)),
            None => None,
        };
        let sigma = match self.sigma {
            Some(c) => {
                let s = point(c, "mm, positive")?;
                if let Some(k) = s.iter().position(|v| *v <= 0.0) {
                    return Err(row.error(&format!(
                        "field {}: measurement σ {} is not positive (expected mm > 0)",
                        c[k] + 1,
                        s[k]
                    )));
                }
                Some(Vector3::from(s))
            }
            None => None,
        };
        let rotation_sigma = match self.srot {
            Some(c) => {
                let s = row.number_within(c, "deg, positive", MAX_ANGLE_DEG)?;
                if s <= 0.0 {
                    return Err(row.error(&format!(
                        "field {}: orientation σ {s} is not positive (expected deg > 0)",
                        c + 1
                    )));
                }
                Some(s)
            }
            None => None,
        };
        let text = |column: Option<usize>| {
            column
                .map(|c| row.text(c))
                .filter(|r| !r.is_empty())
                .map(String::from)
        };
        Ok(MeasuredPoint {
            joints,
            position: Point3::from(xyz),
            region: text(self.region),
            session: text(self.session),
            controller_tcp,
            orientation,
            sigma,
            rotation_sigma,
            line: row.line(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> anyhow::Result<MeasurementSet> {
        MeasurementSet::from_reader(text.as_bytes(), "m.csv", 2)
    }

    #[test]
    fn reads_all_columns_and_round_trips() {
        let set = read("q1,q2,x,y,z,tcp_x,tcp_y,tcp_z,rx,ry,rz,region\n1,2,3,4,5,6,7,8,9,10,11,A\n0.5,-1,0,0,0,1,1,1,0,0,0,B\n").unwrap();
        assert_eq!(
            set.groups(),
            Some((vec!["A".to_string(), "B".to_string()], "region"))
        );
        let days = read("q1,q2,x,y,z,region,session\n1,2,3,4,5,A,mon\n1,2,3,4,5,A,tue\n").unwrap();
        assert_eq!(
            days.groups(),
            Some((vec!["mon".to_string(), "tue".to_string()], "session"))
        );
        let mut back = Vec::new();
        days.to_writer(&mut back).unwrap();
        assert!(
            String::from_utf8(back)
                .unwrap()
                .starts_with("q1,q2,x,y,z,region,session\n")
        );
        assert_eq!(set.points.len(), 2);
        assert_eq!(set.points[0].joints, vec![1.0, 2.0]);
        assert_eq!(set.points[1].region.as_deref(), Some("B"));
        assert_eq!(set.regions(), vec!["A", "B"]);
        let mut out = Vec::new();
        set.to_writer(&mut out).unwrap();
        let again = read(std::str::from_utf8(&out).unwrap()).unwrap();
        assert_eq!(again, set);
    }

    #[test]
    fn numbers_are_written_at_a_stated_resolution_and_never_as_minus_zero() {
        assert_eq!(format_number(45.00000000000001), "45");
        assert_eq!(format_number(-0.0), "0");
        assert_eq!(format_number(-1e-12), "0");
        assert_eq!(format_number(29.175000000000004), "29.175");
        assert_eq!(format_number(1367.42338099899), "1367.423380999");
        assert_eq!(format_number(-600.0), "-600");
        assert_eq!(format_number(0.5e-9 * 3.0), "0.000000002");
    }

    #[test]
    fn rejects_bad_rows_with_line_and_column() {
        let err = read("q1,q2,x,y,z\n1,2,3,4,5\n1,abc,3,4,5\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("m.csv:3:2"), "{err}");
        assert!(err.contains("expected a number"), "{err}");
        let err = read("q1,q2,x,y,z\n1,2,3,NaN,5\n").unwrap_err().to_string();
        assert!(err.contains("m.csv:2:4") && err.contains("finite"), "{err}");
        let err = read("q1,q2,x,y,z\n1,2,3,4\n").unwrap_err().to_string();
        assert!(err.contains("m.csv:2"), "{err}");
    }

    #[test]
    fn rejects_wrong_joint_count_and_unknown_columns() {
        let err = read("q1,x,y,z\n1,3,4,5\n").unwrap_err().to_string();
        assert!(err.contains("missing column `q2`"), "{err}");
        let err = read("q1,q2,q3,x,y,z\n1,2,3,3,4,5\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.csv:1:3") && err.contains("unknown column `q3`"),
            "{err}"
        );
        let err = read("q1,q2,x,y,z,tcp_x\n1,2,3,4,5,6\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("must come together"), "{err}");
        let err = read("q1,q2,x,y,z\n").unwrap_err().to_string();
        assert!(err.contains("no data rows"), "{err}");
    }

    #[test]
    fn reads_per_point_sigma_and_rejects_a_non_positive_one() {
        let set = read("q1,q2,x,y,z,sx,sy,sz\n1,2,3,4,5,0.1,0.2,0.3\n").unwrap();
        assert_eq!(set.points[0].sigma, Some(Vector3::new(0.1, 0.2, 0.3)));
        assert_eq!(set.points[0].line, 2);
        let mut out = Vec::new();
        set.to_writer(&mut out).unwrap();
        assert_eq!(read(std::str::from_utf8(&out).unwrap()).unwrap(), set);
        let err = read("q1,q2,x,y,z,sx,sy,sz\n1,2,3,4,5,0.1,0,0.3\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.csv:2") && err.contains("not positive"),
            "{err}"
        );
    }

    #[test]
    fn reads_orientation_sigma_and_rejects_bad_values_with_line_and_field() {
        let header = "q1,q2,x,y,z,rx,ry,rz,srot\n";
        let set = read(&format!("{header}1,2,3,4,5,0,90,0,0.01\n")).unwrap();
        assert_eq!(set.points[0].rotation_sigma, Some(0.01));
        let mut out = Vec::new();
        set.to_writer(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("q1,q2,x,y,z,rx,ry,rz,srot\n"), "{text}");
        assert_eq!(read(&text).unwrap(), set);
        for (bad, what) in [
            ("0", "not positive"),
            ("-0.1", "not positive"),
            ("abc", "expected a number"),
            ("inf", "finite"),
        ] {
            let err = read(&format!(
                "{header}1,2,3,4,5,0,90,0,0.01\n1,2,3,4,5,0,90,0,{bad}\n"
            ))
            .unwrap_err()
            .to_string();
            assert!(
                err.contains("m.csv:3") && err.contains(what),
                "{bad}: {err}"
            );
            assert!(err.contains("9"), "names the field: {err}");
        }
        let err = read("q1,q2,x,y,z,srot\n1,2,3,4,5,0.01\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.csv:1:6") && err.contains("rx, ry, rz"),
            "{err}"
        );
    }
}
