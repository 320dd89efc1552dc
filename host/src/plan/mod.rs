//! The acquisition plan: cubic calibration volumes (Figs. 8–9) turned into joint targets by
//! inverse kinematics on the nominal model, every point checked before the first move.
//!
//! Each cube position keeps its place; with a `[plan] cone` its TCP orientation is chosen from
//! a pool of feasible candidates ([`pool`], [`feasibility`]) to maximise the observability of
//! the error parameters ([`design`]), and the points are visited in a short order ([`order`]).
//! Held-out and validation points are drawn at random orientations, redrawn when infeasible.

pub mod accuracy;
pub mod design;
pub mod feasibility;
pub mod order;
pub mod pool;

use anyhow::bail;
use nalgebra::{Isometry3, Point3, Translation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::ik::{IkError, IkOptions, InverseKinematics, MultiStartOptions};
use robcal_sdk::kinematics::reach::{OutOfReach, WristReach};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_sdk::model::RobotModelFile;

pub use crate::job::Criterion;
use design::DesignSpace;
use feasibility::Feasibility;
use pool::{OrientationRange, candidates_along, tool_axis};

use crate::job::{CubePattern, Job, Volume};
use crate::role::Role;

/// Which held-out set a held-out point belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HeldOutSet {
    /// Inside the cube, at orientations within the plan's spread.
    Spread,
    /// Inside the cube, at the nominal orientation (the calibration's cone axis).
    Nominal,
    /// Outside the cube (within the plan's outside margin), at orientations within the spread.
    Outside,
}

/// One planned point.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPoint {
    /// Position in the acquisition order, from 0.
    pub index: usize,
    /// The volume it belongs to.
    pub region: String,
    /// Calibration or held-out.
    pub role: Role,
    /// For a held-out point, its set.
    pub held_out: Option<HeldOutSet>,
    /// The TCP target in the nominal model's base frame (mm).
    pub target: Isometry3<f64>,
    /// Model joints from nominal IK (rad / mm).
    pub joints: Vec<f64>,
}

/// Validation targets of one region (poses in the nominal base frame, mm).
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationTargets {
    /// The region.
    pub region: String,
    /// Target poses.
    pub targets: Vec<Isometry3<f64>>,
    /// Model joints reaching each target on the nominal model (rad / mm).
    pub joints: Vec<Vec<f64>>,
}

/// How one volume's calibration orientations were chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeDesign {
    /// The region.
    pub region: String,
    /// Feasible candidate poses in the pool.
    pub candidates: usize,
    /// Dimension of the parameter subspace the pool identifies.
    pub dimension: usize,
    /// The criterion maximised.
    pub criterion: Criterion,
    /// Its value for the chosen poses.
    pub chosen: f64,
    /// Its value for the nominal orientation at every position, when feasible everywhere.
    pub nominal: Option<f64>,
    /// Its value for a random feasible orientation per position (seeded).
    pub random: f64,
}

/// The whole plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Calibration and held-out points in acquisition order.
    pub points: Vec<PlannedPoint>,
    /// Validation targets per region (empty without a `[validation]` section).
    pub validation: Vec<ValidationTargets>,
    /// Per volume with a calibration cone, how its orientations were chosen.
    pub designs: Vec<VolumeDesign>,
    /// The tool axis in the TCP frame (unit): the last joint's axis at the IK seed, the axis
    /// the orientation cones tilt.
    pub tool_axis: Unit<Vector3<f64>>,
}

/// Positions of a cube's pattern around its centre (mm).
pub fn cube_points(center: [f64; 3], side: f64, pattern: CubePattern) -> Vec<Point3<f64>> {
    let h = side / 2.0;
    let c = Vector3::from(center);
    let levels = [-h, 0.0, h];
    let mut out = Vec::new();
    for &x in &levels {
        for &y in &levels {
            for &z in &levels {
                let zeros = [x, y, z].iter().filter(|v| **v == 0.0).count();
                let keep = match pattern {
                    CubePattern::Grid27 => true,
                    CubePattern::Edges12 => zeros == 1,
                };
                if keep {
                    out.push(Point3::from(c + Vector3::new(x, y, z)));
                }
            }
        }
    }
    out
}

/// A uniformly random position inside the cube, or (`outside`) in the cube grown by
/// `margin` on every side but not inside the cube (mm).
fn random_point(volume: &Volume, outside: bool, margin: f64, rng: &mut ChaCha8Rng) -> Point3<f64> {
    let h = volume.side / 2.0;
    let reach = if outside { h + margin.max(1e-6) } else { h };
    loop {
        let v = Vector3::new(
            rng.random_range(-reach..=reach),
            rng.random_range(-reach..=reach),
            rng.random_range(-reach..=reach),
        );
        if !outside || v.amax() > h {
            return Point3::from(Vector3::from(volume.center) + v);
        }
    }
}

/// IK settings of the planner: the first solution found is kept, however far it moves from
/// the previous point (the calibration points are reordered afterwards, and held-out points
/// are random anyway); the other starts are tried only when it fails.
pub fn planning_ik() -> MultiStartOptions {
    MultiStartOptions {
        jump: f64::INFINITY,
        ..MultiStartOptions::default()
    }
}

/// The planner's inverse kinematics ([`planning_ik`]) of one chain, prepared once for many
/// targets.
pub struct PlanningIk {
    ik: InverseKinematics,
    options: MultiStartOptions,
    /// The wrist's reach and joint 3's limits (rad), to refuse before any solve a target no
    /// start can reach; `None` for a chain without a shoulder and a spherical wrist, or for
    /// the exhaustive path.
    reach: Option<(WristReach, (f64, f64))>,
    /// Targets refused by the reach.
    refused: usize,
    /// Solve refused targets too and count those solved (none, if the refusal is right).
    #[cfg(test)]
    audit: Option<usize>,
}

/// Why the planner's inverse kinematics found no joints for a target.
#[derive(Debug, Clone, PartialEq)]
pub enum NotReached {
    /// Every start of the multi-start IK failed; the closest one's error.
    Ik(IkError),
    /// Refused before any start: no joint 3 within its limits reaches the wrist centre.
    OutOfReach(OutOfReach),
}

impl std::fmt::Display for NotReached {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotReached::Ik(e) => e.fmt(f),
            NotReached::OutOfReach(e) => write!(f, "target unreachable: {e}"),
        }
    }
}

impl std::error::Error for NotReached {}

impl PlanningIk {
    /// The planner's IK of `chain` (nominal, δ = 0), refusing out-of-reach targets first.
    pub fn new(chain: &Chain) -> PlanningIk {
        let mut ik = PlanningIk::exhaustive(chain);
        if !ik.options.ik.position_only {
            ik.reach = WristReach::new(chain).map(|r| (r, chain.joint_limits()[2]));
        }
        ik
    }

    /// [`PlanningIk::new`] solving every target by the multi-start IK, none refused before:
    /// the straightforward path, which finds the same joints for every target.
    pub fn exhaustive(chain: &Chain) -> PlanningIk {
        let options = planning_ik();
        PlanningIk {
            ik: InverseKinematics::new(chain, &[], &options.ik),
            options,
            reach: None,
            refused: 0,
            #[cfg(test)]
            audit: None,
        }
    }

    /// Joints reaching `target`: the multi-start IK from `seed`, then (when that fails and
    /// `start` is another place) from `start`.
    pub fn solve(
        &mut self,
        target: &Isometry3<f64>,
        seed: &[f64],
        start: &[f64],
    ) -> Result<Vec<f64>, NotReached> {
        if let Some((reach, q3)) = &self.reach {
            // Every start would end at joint 3's limit, short of the target.
            let IkOptions {
                tolerance_mm,
                tolerance_rad,
                ..
            } = self.options.ik;
            if let Err(e) = reach.check(target, *q3, tolerance_mm, tolerance_rad) {
                self.refused += 1;
                #[cfg(test)]
                if self.audit.is_some() && self.solve_all_starts(target, seed, start).is_ok() {
                    self.audit = self.audit.map(|solved| solved + 1);
                }
                return Err(NotReached::OutOfReach(e));
            }
        }
        self.solve_all_starts(target, seed, start)
    }

    /// How many targets were refused by the wrist's reach before any solve.
    pub fn refused(&self) -> usize {
        self.refused
    }

    fn solve_all_starts(
        &mut self,
        target: &Isometry3<f64>,
        seed: &[f64],
        start: &[f64],
    ) -> Result<Vec<f64>, NotReached> {
        let MultiStartOptions {
            extra_starts, jump, ..
        } = self.options;
        self.ik
            .solve_nearest(target, seed, extra_starts, jump)
            .or_else(|e| {
                // The same solves from the same place would fail the same way.
                if start == seed {
                    return Err(e);
                }
                self.ik.solve_nearest(target, start, extra_starts, jump)
            })
            .map_err(NotReached::Ik)
    }
}

/// Random draws per point before a held-out or validation set is given up as unreachable.
const REDRAWS: usize = 200;

/// Draws `count` feasible poses: random positions (inside the cube or outside it) and
/// orientations from `range`; an infeasible draw is replaced.
#[allow(clippy::too_many_arguments)]
fn draw_poses(
    ik: &mut PlanningIk,
    chain: &Chain,
    volume: &Volume,
    what: &str,
    count: usize,
    outside: Option<f64>,
    range: &OrientationRange,
    feasibility: &Feasibility,
    seed: &mut Vec<f64>,
    start: &[f64],
    rng: &mut ChaCha8Rng,
) -> anyhow::Result<Vec<(Isometry3<f64>, Vec<f64>)>> {
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let mut last = String::new();
        let mut found = None;
        for _ in 0..REDRAWS {
            let p = random_point(volume, outside.is_some(), outside.unwrap_or(0.0), rng);
            let target = Isometry3::from_parts(Translation3::from(p.coords), range.draw(rng));
            match ik
                .solve(&target, seed, start)
                .map_err(|e| e.to_string())
                .and_then(|q| {
                    feasibility.check(chain, &q).map_err(|e| e.to_string())?;
                    Ok(q)
                }) {
                Ok(q) => {
                    found = Some((target, q));
                    break;
                }
                Err(e) => last = e,
            }
        }
        let Some((target, q)) = found else {
            bail!(
                "volume `{}`: no feasible {what} point {} in {REDRAWS} random draws (last: {last})",
                volume.name,
                k + 1
            );
        };
        *seed = q.clone();
        out.push((target, q));
    }
    Ok(out)
}

/// Builds the plan of a job for a model. Calibration positions follow the cube pattern; with
/// a cone their orientations are chosen for observability from feasible candidates; held-out
/// and validation points are drawn and redrawn until feasible. A calibration position no
/// orientation in range can reach is an error naming the volume, the point and why.
pub fn make_plan(job: &Job, model: &RobotModelFile) -> anyhow::Result<Plan> {
    make_plan_with(job, model, Method::FAST)
}

/// The ways to the same plan: the planner's fast paths, or the straightforward ones they are
/// checked against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Method {
    /// Score every swap of the exchange from its own information matrix
    /// ([`DesignSpace::select_recomputing`]) rather than by the determinant lemma.
    pub recomputing_exchange: bool,
    /// Solve every target by the multi-start IK ([`PlanningIk::exhaustive`]), none refused
    /// before by the wrist's reach.
    pub exhaustive_ik: bool,
}

impl Method {
    /// The planner's own paths.
    pub const FAST: Method = Method {
        recomputing_exchange: false,
        exhaustive_ik: false,
    };
    /// The straightforward paths throughout.
    pub const STRAIGHTFORWARD: Method = Method {
        recomputing_exchange: true,
        exhaustive_ik: true,
    };
}

/// [`make_plan`] by `method`: every method plans alike.
pub fn make_plan_with(job: &Job, model: &RobotModelFile, method: Method) -> anyhow::Result<Plan> {
    let select = if method.recomputing_exchange {
        DesignSpace::select_recomputing
    } else {
        DesignSpace::select
    };
    let mut ik = if method.exhaustive_ik {
        PlanningIk::exhaustive(model.chain())
    } else {
        PlanningIk::new(model.chain())
    };
    plan_by(job, model, select, &mut ik)
}

/// [`make_plan`] choosing orientations by `select` and solving every target by `ik` (a
/// [`PlanningIk`] of the model's chain).
fn plan_by(
    job: &Job,
    model: &RobotModelFile,
    select: fn(&DesignSpace, Criterion) -> Vec<usize>,
    ik: &mut PlanningIk,
) -> anyhow::Result<Plan> {
    let chain = model.chain();
    let n = chain.joint_count();
    let kinds = chain.joint_kinds();
    let plan_section = &job.plan;
    let mut seed = match &plan_section.ik_seed {
        Some(s) if s.len() != n => bail!(
            "{}: [plan] ik_seed has {} values; the robot has {n} joints",
            job.path.display(),
            s.len()
        ),
        Some(s) => crate::io::units::joints_from_file(s, &kinds),
        None => vec![0.0; n],
    };
    let start_seed = seed.clone();
    let axis = tool_axis(chain, &start_seed);
    let mut rng = ChaCha8Rng::seed_from_u64(job.job.seed);
    let mut points = Vec::new();
    let mut validation = Vec::new();
    let mut designs = Vec::new();
    let push = |points: &mut Vec<PlannedPoint>, region: &str, role, set, target, joints| {
        points.push(PlannedPoint {
            index: points.len(),
            region: region.to_string(),
            role,
            held_out: set,
            target,
            joints,
        });
    };
    for volume in &job.volumes {
        let [rx, ry, rz] = volume
            .orientation
            .unwrap_or(plan_section.orientation)
            .map(f64::to_radians);
        let nominal = rotation_from_fixed_xyz(rx, ry, rz);
        let calibration_range = OrientationRange {
            nominal,
            tool_axis: axis,
            cone: plan_section.cone.to_radians(),
            turn: plan_section.turn.to_radians(),
        };
        let spread = OrientationRange {
            cone: plan_section.orientation_spread.to_radians(),
            turn: plan_section.spread_turn.to_radians(),
            ..calibration_range
        };
        let positions = cube_points(volume.center, volume.side, volume.pattern()?);
        let not_reachable = |k: usize, p: &Point3<f64>, why: String| {
            anyhow::anyhow!(
                "{}: volume `{}`, calibration point {} at ({:.1}, {:.1}, {:.1}) mm is not reachable: {why}",
                job.path.display(),
                volume.name,
                k + 1,
                p.x,
                p.y,
                p.z
            )
        };
        if calibration_range.is_fixed() {
            // The nominal orientation everywhere, in the cube's order.
            for (k, position) in positions.iter().enumerate() {
                let target = Isometry3::from_parts(Translation3::from(position.coords), nominal);
                let q = ik
                    .solve(&target, &seed, &start_seed)
                    .map_err(|e| not_reachable(k, position, e.to_string()))?;
                seed = q.clone();
                push(
                    &mut points,
                    &volume.name,
                    Role::Calibration,
                    None,
                    target,
                    q,
                );
            }
        } else {
            let feasibility = Feasibility::new(chain, plan_section, true);
            let per_position = plan_section.pool.div_ceil(positions.len()).max(1);
            let pool = candidates_along(
                ik,
                chain,
                &positions,
                &calibration_range,
                &feasibility,
                per_position,
                4 * per_position,
                &seed,
                &mut rng,
            )
            .map_err(|(k, e)| {
                not_reachable(
                    k,
                    &positions[k],
                    format!(
                        "no feasible pose among {} orientations within {}° of the nominal \
                         (last: {})",
                        e.tried, plan_section.cone, e.reason
                    ),
                )
            })?;
            let nominal_first = pool
                .iter()
                .all(|c| c[0].target.rotation.angle_to(&nominal) < 1e-12);
            if let Some(last) = pool.last() {
                seed.clone_from(&last[0].joints);
            }
            let joints: Vec<Vec<Vec<f64>>> = pool
                .iter()
                .map(|c| c.iter().map(|c| c.joints.clone()).collect())
                .collect();
            let space = DesignSpace::new(
                chain,
                &joints,
                job.identification
                    .min_singular_ratio
                    .unwrap_or(crate::identification::options::DEFAULT_MIN_SINGULAR_RATIO),
            );
            let criterion = plan_section.criterion;
            let choice = select(&space, criterion);
            let random_choice: Vec<usize> =
                pool.iter().map(|c| rng.random_range(0..c.len())).collect();
            designs.push(VolumeDesign {
                region: volume.name.clone(),
                candidates: joints.iter().map(Vec::len).sum(),
                dimension: space.dimension(),
                criterion,
                chosen: space.value(criterion, &choice),
                nominal: nominal_first.then(|| space.value(criterion, &vec![0; pool.len()])),
                random: space.value(criterion, &random_choice),
            });
            let chosen: Vec<&pool::Candidate> =
                pool.iter().zip(&choice).map(|(c, &k)| &c[k]).collect();
            let chosen_joints: Vec<Vec<f64>> = chosen.iter().map(|c| c.joints.clone()).collect();
            for i in order::nearest_neighbour(&chosen_joints, &seed) {
                push(
                    &mut points,
                    &volume.name,
                    Role::Calibration,
                    None,
                    chosen[i].target,
                    chosen[i].joints.clone(),
                );
                seed = chosen[i].joints.clone();
            }
        }
        let check_feasibility = Feasibility::new(chain, plan_section, !spread.is_fixed());
        let fixed = OrientationRange {
            cone: 0.0,
            turn: 0.0,
            ..spread
        };
        for (set, count, outside, range) in [
            (HeldOutSet::Spread, plan_section.held_out, None, &spread),
            (
                HeldOutSet::Nominal,
                plan_section.held_out_nominal,
                None,
                &fixed,
            ),
            (
                HeldOutSet::Outside,
                plan_section.held_out_outside,
                Some(plan_section.outside_margin),
                &spread,
            ),
        ] {
            let feasibility = if range.is_fixed() {
                Feasibility::new(chain, plan_section, false)
            } else {
                check_feasibility.clone()
            };
            for (target, q) in draw_poses(
                ik,
                chain,
                volume,
                "held-out",
                count,
                outside,
                range,
                &feasibility,
                &mut seed,
                &start_seed,
                &mut rng,
            )
            .map_err(|e| anyhow::anyhow!("{}: {e}", job.path.display()))?
            {
                push(
                    &mut points,
                    &volume.name,
                    Role::HeldOut,
                    Some(set),
                    target,
                    q,
                );
            }
        }
        if let Some(v) = &job.validation {
            let drawn = draw_poses(
                ik,
                chain,
                volume,
                "validation",
                v.points,
                None,
                &spread,
                &check_feasibility,
                &mut seed,
                &start_seed,
                &mut rng,
            )
            .map_err(|e| anyhow::anyhow!("{}: {e}", job.path.display()))?;
            let (targets, joints) = drawn.into_iter().unzip();
            validation.push(ValidationTargets {
                region: volume.name.clone(),
                targets,
                joints,
            });
        }
    }
    Ok(Plan {
        points,
        validation,
        designs,
        tool_axis: axis,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::irb2000_path;

    fn default_job(edit: impl Fn(&mut Job)) -> (Job, RobotModelFile) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/jobs/irb2000-virtual.toml");
        let mut job = Job::read(&path).unwrap();
        edit(&mut job);
        (job, crate::io::load_robot(&irb2000_path()).unwrap())
    }

    /// Angle between the tool axes of two orientations (deg).
    fn tilt_deg(
        chain: &robcal_sdk::kinematics::Chain,
        a: &Isometry3<f64>,
        b: &Isometry3<f64>,
    ) -> f64 {
        let axis = tool_axis(chain, &[0.0; 6]);
        (a.rotation * axis.into_inner())
            .angle(&(b.rotation * axis.into_inner()))
            .to_degrees()
    }

    /// A 30° spread never fails at reachable positions: every point is planned, within its
    /// cone, inside the joint limits, for several seeds.
    #[test]
    fn spread_up_to_the_cone_limit_never_fails() {
        for seed in [1, 2] {
            let (job, model) = default_job(|j| {
                j.job.seed = seed;
                j.plan.cone = 30.0;
                j.plan.orientation_spread = 30.0;
            });
            let chain = model.chain();
            let plan = make_plan(&job, &model).unwrap_or_else(|e| panic!("seed {seed}: {e:#}"));
            let nominal = Isometry3::from_parts(
                Translation3::identity(),
                rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0),
            );
            let limits = chain.joint_limits();
            let mut tilted = 0;
            for p in &plan.points {
                let t = tilt_deg(chain, &p.target, &nominal);
                assert!(
                    t <= 30.0 + 1e-6,
                    "{} point {} tilted {t:.2}°",
                    p.region,
                    p.index
                );
                tilted += usize::from(t > 5.0);
                let reached = chain.forward(&p.joints, &[]);
                assert!((reached.translation.vector - p.target.translation.vector).norm() < 1e-5);
                for (v, (lo, hi)) in p.joints.iter().zip(&limits) {
                    assert!(v >= lo && v <= hi);
                }
            }
            assert!(
                tilted > plan.points.len() / 2,
                "only {tilted} points tilted"
            );
            for v in &plan.validation {
                assert_eq!(v.targets.len(), 10);
                for t in &v.targets {
                    assert!(tilt_deg(chain, t, &nominal) <= 30.0 + 1e-6);
                }
            }
        }
    }

    /// Per volume, the chosen orientations beat a random feasible choice on the criterion,
    /// the pool holds at least 500 feasible candidates, and each cube position keeps its place.
    #[test]
    fn chosen_orientations_beat_random_ones() {
        for criterion in [Criterion::D, Criterion::O3] {
            let (job, model) = default_job(|j| {
                j.plan.criterion = criterion;
                // An external (12 points) and an internal (27 points) cube.
                j.volumes.drain(1..2);
                j.volumes.truncate(2);
                j.validation = None;
                j.plan.held_out = 0;
                j.plan.held_out_nominal = 0;
                j.plan.held_out_outside = 0;
            });
            let plan = make_plan(&job, &model).unwrap();
            assert_eq!(plan.designs.len(), 2);
            for d in &plan.designs {
                assert!(
                    d.candidates >= 500,
                    "{}: {} candidates",
                    d.region,
                    d.candidates
                );
                assert!(
                    d.chosen > d.random,
                    "{} {:?}: chosen {} ≤ random {}",
                    d.region,
                    criterion,
                    d.chosen,
                    d.random
                );
                if let Some(nominal) = d.nominal {
                    assert!(d.chosen > nominal);
                }
            }
            for volume in &job.volumes {
                let mut planned: Vec<[i64; 3]> = plan
                    .points
                    .iter()
                    .filter(|p| p.region == volume.name && p.role == Role::Calibration)
                    .map(|p| p.target.translation.vector.map(|v| v.round() as i64).into())
                    .collect();
                let mut cube: Vec<[i64; 3]> =
                    cube_points(volume.center, volume.side, volume.pattern().unwrap())
                        .iter()
                        .map(|p| p.coords.map(|v| v.round() as i64).into())
                        .collect();
                planned.sort();
                cube.sort();
                assert_eq!(planned, cube, "{}", volume.name);
            }
        }
    }

    /// The default job planned with the lemma exchange and with the straightforward one: the
    /// same plan, point for point and joint for joint, under `D` (the job's) and `O1`.
    #[test]
    fn lemma_and_straightforward_exchanges_plan_alike() {
        for criterion in [Criterion::D, Criterion::O1] {
            let (job, model) = default_job(|j| j.plan.criterion = criterion);
            let fast = make_plan(&job, &model).unwrap();
            let recomputing = Method {
                recomputing_exchange: true,
                ..Method::FAST
            };
            let straightforward = make_plan_with(&job, &model, recomputing).unwrap();
            assert_eq!(fast.designs.len(), 5);
            assert!(fast == straightforward, "{criterion:?}: the plans differ");
        }
    }

    /// On the default job, every target the wrist's reach refuses is one the multi-start IK
    /// fails on from every start (each refused target solved anyway), some are refused, and
    /// the plan is the one solving every target gives.
    #[test]
    fn targets_refused_by_the_reach_are_those_no_start_reaches() {
        let (job, model) = default_job(|_| {});
        let mut audited = PlanningIk::new(model.chain());
        audited.audit = Some(0);
        let plan = plan_by(&job, &model, DesignSpace::select, &mut audited).unwrap();
        println!("{} targets refused by the reach", audited.refused());
        assert_eq!(audited.audit, Some(0), "a refused target was solved");
        assert!(audited.refused() > 20, "{} refused", audited.refused());
        let exhaustive = Method {
            exhaustive_ik: true,
            ..Method::FAST
        };
        assert!(plan == make_plan_with(&job, &model, exhaustive).unwrap());
    }

    /// `cone = 0` keeps the fixed-orientation plan: the nominal orientation in cube order.
    #[test]
    fn zero_cone_keeps_the_fixed_orientation() {
        let (job, model) = default_job(|j| {
            j.plan.cone = 0.0;
            j.plan.turn = 0.0;
            j.volumes.truncate(1);
        });
        let plan = make_plan(&job, &model).unwrap();
        assert!(plan.designs.is_empty());
        let nominal = rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0);
        let volume = &job.volumes[0];
        let cube = cube_points(volume.center, volume.side, volume.pattern().unwrap());
        let cal: Vec<&PlannedPoint> = plan
            .points
            .iter()
            .filter(|p| p.role == Role::Calibration)
            .collect();
        assert_eq!(cal.len(), cube.len());
        for (p, c) in cal.iter().zip(&cube) {
            assert!(p.target.rotation.angle_to(&nominal) < 1e-12);
            assert!((p.target.translation.vector - c.coords).norm() < 1e-9);
        }
    }

    /// A position no orientation reaches is an error naming the volume, the point and why.
    #[test]
    fn unreachable_position_names_volume_and_point() {
        let (job, model) = default_job(|j| {
            j.volumes.truncate(1);
            j.volumes[0].center = [2600.0, 600.0, 900.0];
        });
        let err = format!("{:#}", make_plan(&job, &model).unwrap_err());
        assert!(
            err.contains("external-left")
                && err.contains("calibration point 1")
                && err.contains("not reachable")
                && err.contains("no feasible pose"),
            "{err}"
        );
    }

    /// The move order is no longer than visiting the points as listed.
    #[test]
    fn nearest_neighbour_order_shortens_the_travel() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let joints: Vec<Vec<f64>> = (0..30)
            .map(|_| (0..6).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let start = vec![0.0; 6];
        let listed: Vec<usize> = (0..joints.len()).collect();
        let ordered = order::nearest_neighbour(&joints, &start);
        let mut sorted = ordered.clone();
        sorted.sort();
        assert_eq!(sorted, listed);
        assert!(order::travel(&joints, &ordered, &start) < order::travel(&joints, &listed, &start));
    }

    #[test]
    fn cube_patterns_have_the_papers_counts() {
        let grid = cube_points([0.0; 3], 600.0, CubePattern::Grid27);
        assert_eq!(grid.len(), 27);
        let edges = cube_points([0.0; 3], 600.0, CubePattern::Edges12);
        assert_eq!(edges.len(), 12);
        for p in &edges {
            // An edge midpoint: one coordinate at the centre, two on the faces.
            let on_face = p
                .coords
                .iter()
                .filter(|v| (v.abs() - 300.0).abs() < 1e-12)
                .count();
            assert_eq!(on_face, 2);
        }
    }
}
