//! Robot programs compensated from a calibration of the virtual cell and run on its simulated
//! robot: `robcal run` plans and measures the default job, `robcal identify` calibrates its
//! measurement file, `robcal compensate --program` rewrites a RAPID module and a KRL data file,
//! and the cell's own controller runs them with its nominal inverse kinematics. The test reads
//! where the simulated robot's TCP really is; nothing of the code under test moves it.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
use robcal_sdk::kinematics::{Chain, fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::{ProgramFormat, RobotController};
use robcal_tests::{assert_success, nominal_path, robcal, workspace_root};
use robcal_virtual_cell::{ControllerSettings, VirtualController};

/// Targets per program.
const TARGETS: usize = 26;
/// Largest tilt of the tool axis from pointing down (deg).
const TILT_DEG: f64 = 25.0;

/// The default job's `[controller.settings]`, in a cell of the test's own.
fn cell_settings(cell: &str) -> ControllerSettings {
    let job = workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let job: toml::Table = toml::from_str(&std::fs::read_to_string(job).unwrap()).unwrap();
    let mut settings = job["controller"]["settings"].as_table().unwrap().clone();
    settings.insert("cell".into(), cell.into());
    ControllerSettings::from_toml(&toml::to_string(&settings).unwrap()).unwrap()
}

/// The rigid motion that best maps `from` onto `to` (least squares, Kabsch), written here so
/// that the reference frame does not come from the code under test.
fn rigid_fit(from: &[Point3<f64>], to: &[Point3<f64>]) -> Isometry3<f64> {
    let n = from.len() as f64;
    let ca = from.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let cb = to.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let h: Matrix3<f64> = from
        .iter()
        .zip(to)
        .map(|(a, b)| (a.coords - ca) * (b.coords - cb).transpose())
        .sum();
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (v_t.transpose() * u.transpose()).determinant().signum();
    let r = v_t.transpose() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_matrix(&r);
    Isometry3::from_parts(Translation3::from(cb - rotation * ca), rotation)
}

/// The controller's base frame in the measuring frame as the documentation defines it (the
/// controller's nominal model placed by a rigid fit onto the TCP positions), taken on the
/// simulated robot's true TCP at the calibration joints of the job's measurement file.
fn true_controller_frame(controller: &VirtualController, measurements: &Path) -> Isometry3<f64> {
    let set = robcal::io::MeasurementSet::read(measurements, 6).unwrap();
    controller
        .cell()
        .with(|cell| {
            let (nominal, truth): (Vec<Point3<f64>>, Vec<Point3<f64>>) = set
                .points
                .iter()
                .map(|p| {
                    let q: Vec<f64> = p.joints.iter().map(|v| v.to_radians()).collect();
                    let q = cell.mapping().to_model(&q);
                    (
                        Point3::from(cell.controller_chain().forward(&q, &[]).translation.vector),
                        Point3::from(cell.robot().true_tcp(&q).translation.vector),
                    )
                })
                .unzip();
            rigid_fit(&nominal, &truth)
        })
        .unwrap()
}

/// A fixed LCG in [0, 1).
struct Draws(u64);

impl Draws {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `TARGETS` TCP poses in the controller's base frame inside the job's internal 600 mm cube
/// (centre 1100, 0, 900 mm), the tool axis tilted up to `TILT_DEG` from pointing down (four of
/// them by exactly that) and turned up to ±60° about itself.
fn program_poses(seed: u64) -> Vec<Isometry3<f64>> {
    let mut draws = Draws(seed);
    let down = rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0);
    // The tool axis in the TCP frame: the one that points down at the nominal orientation.
    let axis = Unit::new_normalize(down.inverse() * -Vector3::z());
    let e1 = axis.cross(&Vector3::y()).normalize();
    let e2 = axis.cross(&e1);
    (0..TARGETS)
        .map(|k| {
            let p = Vector3::new(1100.0, 0.0, 900.0)
                + Vector3::new(draws.next(), draws.next(), draws.next()).map(|v| (v - 0.5) * 500.0);
            let phi = draws.next() * std::f64::consts::TAU;
            let tilt = if k % 7 == 3 {
                TILT_DEG
            } else {
                draws.next() * TILT_DEG
            };
            let turn = (draws.next() - 0.5) * 120.0;
            let tilt_axis = Unit::new_normalize(e1 * phi.cos() + e2 * phi.sin());
            let rotation = down
                * UnitQuaternion::from_axis_angle(&tilt_axis, tilt.to_radians())
                * UnitQuaternion::from_axis_angle(&axis, turn.to_radians());
            Isometry3::from_parts(Translation3::from(p), rotation)
        })
        .collect()
}

/// The user frame of the RAPID work object `wCell`: 150, −100, −50 mm, turned 5° about z.
fn rapid_uframe() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(150.0, -100.0, -50.0),
        rotation_from_fixed_xyz(0.0, 0.0, 5f64.to_radians()),
    )
}

/// Its object frame: 20, 10, 5 mm, tilted 2° about x.
fn rapid_oframe() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(20.0, 10.0, 5.0),
        rotation_from_fixed_xyz(2f64.to_radians(), 0.0, 0.0),
    )
}

/// `wCell` in the controller's base frame: uframe · oframe.
fn rapid_wobj() -> Isometry3<f64> {
    rapid_uframe() * rapid_oframe()
}

/// KRL's `BASE_DATA[1]` of the test's `$config.dat`.
fn krl_base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(300.0, -250.0, 120.0),
        rotation_from_fixed_xyz(
            (-2f64).to_radians(),
            1.5f64.to_radians(),
            25f64.to_radians(),
        ),
    )
}

fn quaternion(q: &UnitQuaternion<f64>) -> String {
    format!("[{:.9},{:.9},{:.9},{:.9}]", q.w, q.i, q.j, q.k)
}

/// A RAPID module moving through `poses` (controller frame) with tool `tSMR` in work object
/// `wCell`; configuration data from the nominal IK, each target from the previous one.
fn rapid_module(nominal: &Chain, poses: &[Isometry3<f64>]) -> String {
    let wobj = rapid_wobj();
    let (uframe, oframe) = (rapid_uframe(), rapid_oframe());
    let mut text = String::from("MODULE Landing\n");
    text.push_str(
        "  PERS tooldata tSMR:=[TRUE,[[0,0,100],[1,0,0,0]],[0.5,[0,0,50],[1,0,0,0],0,0,0]];\n",
    );
    let t = |i: &Isometry3<f64>| {
        let v = i.translation.vector;
        format!("[{},{},{}]", v.x, v.y, v.z)
    };
    text.push_str(&format!(
        "  TASK PERS wobjdata wCell:=[FALSE,TRUE,\"\",[{},{}],[{},{}]];\n",
        t(&uframe),
        quaternion(&uframe.rotation),
        t(&oframe),
        quaternion(&oframe.rotation)
    ));
    let mut seed = vec![0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    for (k, pose) in poses.iter().enumerate() {
        let q = inverse_kinematics(nominal, pose, &seed, &[], &IkOptions::default()).unwrap();
        let local = wobj.inverse() * pose;
        let p = local.translation.vector;
        text.push_str(&format!(
            "  CONST robtarget p{} := [[{:.3},{:.3},{:.3}],{},{},[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];\n",
            k + 1,
            p.x,
            p.y,
            p.z,
            quaternion(&local.rotation),
            robcal_tests::rapid_configuration(&q, 0)
        ));
        seed = q;
    }
    text.push_str("  PROC main()\n");
    for k in 0..poses.len() {
        text.push_str(&format!(
            "    MoveL p{}, v200, fine, tSMR\\WObj:=wCell;\n",
            k + 1
        ));
    }
    text.push_str("  ENDPROC\nENDMODULE\n");
    text
}

/// KRL `X Y Z A B C` of a pose (mm, deg; R = Rz(A)·Ry(B)·Rx(C)).
fn krl_frame(pose: &Isometry3<f64>) -> String {
    let p = pose.translation.vector;
    let [c, b, a] = fixed_xyz_from_rotation(&pose.rotation).map(f64::to_degrees);
    format!(
        "X {:.3},Y {:.3},Z {:.3},A {a:.4},B {b:.4},C {c:.4}",
        p.x, p.y, p.z
    )
}

/// A KRL data file of `poses` (controller frame) as E6POS points on tool 1 and base 1.
fn krl_dat(poses: &[Isometry3<f64>]) -> String {
    let base = krl_base();
    let mut text = String::from("DEFDAT  LANDING PUBLIC\n");
    for (k, pose) in poses.iter().enumerate() {
        text.push_str(&format!(
            "DECL E6POS XP{}={{{},E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0}}\n",
            k + 1,
            krl_frame(&(base.inverse() * pose))
        ));
        text.push_str(&format!(
            "DECL FDAT FP{}={{TOOL_NO 1,BASE_NO 1,IPO_FRAME #BASE,POINT2[] \" \"}}\n",
            k + 1
        ));
    }
    text.push_str("ENDDAT\n");
    text
}

/// The controller's `$config.dat` of the KRL program: tool 1 the measured reflector 100 mm
/// along the flange's z, base 1 [`krl_base`].
fn config_dat() -> String {
    let tool = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 100.0),
        UnitQuaternion::identity(),
    );
    format!(
        "DEFDAT  $CONFIG PUBLIC\nDECL FRAME TOOL_DATA[16]\nTOOL_DATA[1]={{{}}}\nDECL FRAME BASE_DATA[32]\nBASE_DATA[1]={{{}}}\nENDDAT\n",
        krl_frame(&tool),
        krl_frame(&krl_base())
    )
}

fn format(name: &str) -> Box<dyn ProgramFormat> {
    robcal_tests::registry()
        .create::<dyn ProgramFormat>(name, "", "test")
        .unwrap()
}

/// Runs `robcal compensate --program` with `calibrated`; the compensated text and the JSON
/// report's rows. Asserts success.
fn compensate(
    dir: &Path,
    calibrated: &Path,
    program: &Path,
    extra: &[&str],
) -> (String, Vec<serde_json::Value>) {
    let stem = format!(
        "{}-{}",
        calibrated.file_stem().unwrap().to_string_lossy(),
        program.file_name().unwrap().to_string_lossy()
    );
    let output = dir.join(format!("compensated-{stem}"));
    let report = dir.join(format!("report-{stem}.json"));
    let nominal = nominal_path();
    let mut args = vec![
        "compensate",
        "--nominal",
        &nominal,
        "--calibrated",
        calibrated.to_str().unwrap(),
        "--program",
        program.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--iterate",
        "--max-correction",
        "10",
    ];
    args.extend_from_slice(extra);
    let o = robcal(&args);
    assert_success(&o);
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    (
        std::fs::read_to_string(&output).unwrap(),
        rows.as_array().unwrap().clone(),
    )
}

/// Runs the program's targets on the virtual cell as its controller does (nominal IK of
/// `wobj · target`, from the joints it stands at), starting at the job's home posture; the
/// simulated robot's true TCP (measuring frame) at each.
fn run_on_cell(
    controller: &mut VirtualController,
    targets: &[Isometry3<f64>],
    wobj: &Isometry3<f64>,
) -> Vec<Isometry3<f64>> {
    controller
        .move_joints(&[0.0, 0.0, 0.0, 0.0, 30f64.to_radians(), 0.0])
        .unwrap();
    targets
        .iter()
        .map(|t| {
            controller.move_linear(&(wobj * t)).unwrap();
            controller.cell().with(|c| c.true_tcp()).unwrap()
        })
        .collect()
}

/// Mean and largest distance (mm) from where the robot landed to the programmed positions
/// placed in the measuring frame by `frame`.
fn landing(
    landed: &[Isometry3<f64>],
    programmed: &[Isometry3<f64>],
    wobj: &Isometry3<f64>,
    frame: &Isometry3<f64>,
) -> (f64, f64) {
    let errors: Vec<f64> = landed
        .iter()
        .zip(programmed)
        .map(|(l, p)| (l.translation.vector - (frame * wobj * p).translation.vector).norm())
        .collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    (mean, errors.iter().cloned().fold(0.0, f64::max))
}

struct Calibrations {
    dir: tempfile::TempDir,
    measurements: PathBuf,
    standalone: PathBuf,
    job: PathBuf,
}

/// `robcal run` of the default job, then `robcal identify --output` on its measurement file.
fn calibrate() -> Calibrations {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("job");
    let job = workspace_root().join("configs/jobs/irb2000-virtual.toml");
    assert_success(&robcal(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]));
    let measurements = out.join("measurements.csv");
    let standalone = dir.path().join("identified.toml");
    assert_success(&robcal(&[
        "identify",
        "--robot",
        &nominal_path(),
        "--data",
        measurements.to_str().unwrap(),
        "--output",
        standalone.to_str().unwrap(),
    ]));
    Calibrations {
        measurements,
        standalone,
        job: out.join("calibrated.toml"),
        dir,
    }
}

/// Programmed and compensated targets of one program, as its format reads them.
fn targets(format: &dyn ProgramFormat, text: &str) -> Vec<Isometry3<f64>> {
    format
        .parse(text)
        .unwrap()
        .targets
        .iter()
        .map(|t| t.pose)
        .collect()
}

/// Largest position (mm) and orientation (rad) difference between two target lists.
fn largest_difference(a: &[Isometry3<f64>], b: &[Isometry3<f64>]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold((0.0f64, 0.0f64), |(dp, dr), (x, y)| {
        (
            dp.max((x.translation.vector - y.translation.vector).norm()),
            dr.max(x.rotation.angle_to(&y.rotation)),
        )
    })
}

#[test]
fn programs_compensated_from_identify_land_the_virtual_robot_and_match_the_jobs_model() {
    let cal = calibrate();
    let dir = cal.dir.path();
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let rapid_path = dir.join("landing.mod");
    std::fs::write(
        &rapid_path,
        rapid_module(nominal.chain(), &program_poses(23)),
    )
    .unwrap();
    let krl_path = dir.join("landing.dat");
    std::fs::write(&krl_path, krl_dat(&program_poses(29))).unwrap();
    let config_path = dir.join("config.dat");
    std::fs::write(&config_path, config_dat()).unwrap();
    let krl_extra = ["--frames", config_path.to_str().unwrap()];

    let mut controller = VirtualController::new(&cell_settings("landing")).unwrap();
    let frame = true_controller_frame(&controller, &cal.measurements);
    for (name, path, wobj, extra) in [
        ("rapid", &rapid_path, rapid_wobj(), &[][..]),
        ("krl", &krl_path, krl_base(), &krl_extra[..]),
    ] {
        let program_format = format(name);
        let input = std::fs::read_to_string(path).unwrap();
        let programmed = targets(program_format.as_ref(), &input);
        assert_eq!(programmed.len(), TARGETS);
        let (text, rows) = compensate(dir, &cal.standalone, path, extra);
        assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
        let flagged = rows
            .iter()
            .filter(|r| !r["outside_range"].as_array().unwrap().is_empty())
            .count();
        println!("{name}: {flagged} of {TARGETS} targets outside the calibrated range");
        let compensated = targets(program_format.as_ref(), &text);

        let uncompensated = run_on_cell(&mut controller, &programmed, &wobj);
        let (before_mean, before_max) = landing(&uncompensated, &programmed, &wobj, &frame);
        let landed = run_on_cell(&mut controller, &compensated, &wobj);
        let (mean, max) = landing(&landed, &programmed, &wobj, &frame);
        println!(
            "{name}: {TARGETS} targets, landing error before {before_mean:.3} mm mean \
             ({before_max:.3} max), after {mean:.4} mm mean ({max:.4} max)"
        );
        assert!(before_mean > 1.0, "{name}: off by {before_mean:.3} mm only");
        assert!(mean <= 0.15, "{name}: mean landing error {mean:.4} mm");
        assert!(max <= 0.4, "{name}: largest landing error {max:.4} mm");

        // The job's own calibrated model gives the same program.
        let (job_text, _) = compensate(dir, &cal.job, path, extra);
        let (dp, dr) =
            largest_difference(&compensated, &targets(program_format.as_ref(), &job_text));
        println!(
            "{name}: identify's and the job's models differ by {dp:.2e} mm, {:.2e}° at most \
             (programs byte for byte equal: {})",
            dr.to_degrees(),
            text == job_text
        );
        assert!(dp <= 0.01, "{name}: the programs differ by {dp:.5} mm");
    }
}
