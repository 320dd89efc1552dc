//! A target's configuration data, read by its program format: the host offers the format
//! nominal inverse-kinematics solutions of the target, and the format says which of them the
//! data names. The host knows no notation; a reading it cannot use is an error.

use nalgebra::Isometry3;
use robcal_sdk::kinematics::ik::{InverseKinematics, ik_starts, joint_distance};
use robcal_sdk::kinematics::{Chain, JointKind};
use robcal_sdk::{
    ConfigurationReading, ConfigurationRequest, Error, ProgramFormat, ProgramTarget,
    TargetSolutions,
};

/// Two solutions closer than this (rad / mm, every joint) are one.
const SAME_SOLUTION: f64 = 1e-6;

/// A program format reading its targets' configuration data on the nominal model's joints.
pub struct ConfigurationReader<'a> {
    /// The format, and its name for messages.
    pub format: &'a dyn ProgramFormat,
    /// The format's component name.
    pub format_name: &'a str,
    /// The nominal model, robot TOML text.
    pub nominal: &'a str,
}

impl ConfigurationReader<'_> {
    /// What `target`'s configuration data says of `solutions` (model joints). An error names
    /// the target when the format cannot interpret its data, and the format when its answer
    /// does not fit the question.
    pub fn read(
        &self,
        target: &ProgramTarget,
        solutions: Vec<Vec<f64>>,
    ) -> anyhow::Result<ConfigurationReading> {
        let asked = solutions.len();
        let request = ConfigurationRequest {
            nominal: self.nominal.to_owned(),
            targets: vec![TargetSolutions {
                configuration: target.configuration.clone(),
                solutions,
            }],
        };
        let format = self.format_name;
        let readings = self
            .format
            .configurations(&request)
            .map_err(|e| anyhow::anyhow!("program format `{format}`: {e}"))?;
        let count = readings.len();
        let Ok([reading]) = <[_; 1]>::try_from(readings) else {
            anyhow::bail!(
                "program format `{format}` gave {count} configuration readings for one target"
            );
        };
        let reading = reading.map_err(|e| {
            let message = match e {
                Error::Invalid(m) => m,
                other => other.to_string(),
            };
            anyhow::anyhow!("{}: target `{}`: {message}", target.line, target.name)
        })?;
        if reading.named.is_some() && reading.solutions.len() != asked {
            anyhow::bail!(
                "program format `{format}` read {} configurations for the {asked} solutions of \
                 target `{}` (line {})",
                reading.solutions.len(),
                target.name,
                target.line
            );
        }
        Ok(reading)
    }
}

/// The nominal inverse-kinematics solutions of `target` (controller frame) from the branch
/// starts around `warm` (wrist flip, elbow, shoulder) and `known`, each also with its revolute
/// joints turned by whole turns within their limits: the solutions a format chooses among.
pub fn branches(
    ik: &mut InverseKinematics,
    chain: &Chain,
    target: &Isometry3<f64>,
    warm: &[f64],
    known: &[Vec<f64>],
) -> Vec<Vec<f64>> {
    let mut found: Vec<Vec<f64>> = Vec::new();
    let solved = ik_starts(chain, target, warm, 4)
        .into_iter()
        .filter_map(|start| ik.solve(target, &start).ok());
    for q in known.iter().cloned().chain(solved) {
        for turned in whole_turns(chain, &q) {
            if found
                .iter()
                .all(|f| joint_distance(f, &turned) >= SAME_SOLUTION)
            {
                found.push(turned);
            }
        }
    }
    found
}

/// `q` and every joint vector with its revolute joints turned by whole turns within the
/// limits: the same pose, other axis values.
fn whole_turns(chain: &Chain, q: &[f64]) -> Vec<Vec<f64>> {
    let tau = std::f64::consts::TAU;
    let mut out = vec![q.to_vec()];
    for (j, ((lo, hi), kind)) in chain
        .joint_limits()
        .into_iter()
        .zip(chain.joint_kinds())
        .enumerate()
    {
        if kind != JointKind::Revolute {
            continue;
        }
        let turns: Vec<f64> = (-3..=3)
            .filter(|&k| k != 0)
            .map(|k| q[j] + f64::from(k) * tau)
            .filter(|v| (lo..=hi).contains(v))
            .collect();
        let mut more = Vec::new();
        for base in &out {
            for &v in &turns {
                let mut t = base.clone();
                t[j] = v;
                more.push(t);
            }
        }
        out.extend(more);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use robcal_sdk::kinematics::ik::IkOptions;
    use robcal_sdk::model::RobotModelFile;

    const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");

    #[test]
    fn branches_reach_the_target_in_other_wrists_and_whole_turns() {
        let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap();
        let chain = model.chain();
        // Axis 6 at −100°: it may also stand at 260° (limits ±300°).
        let q = [0.3, 0.2, 0.1, 0.5, 0.6, -100f64.to_radians()];
        let target = chain.forward(&q, &[]);
        let mut ik = InverseKinematics::new(chain, &[], &IkOptions::default());
        let found = branches(&mut ik, chain, &target, &q, &[q.to_vec()]);
        for s in &found {
            let p = chain.forward(s, &[]);
            assert!((p.translation.vector - target.translation.vector).norm() < 1e-6);
            assert!(p.rotation.angle_to(&target.rotation) < 1e-6);
            for (v, (lo, hi)) in s.iter().zip(chain.joint_limits()) {
                assert!((lo..=hi).contains(v), "{s:?}");
            }
        }
        let has = |want: &[f64]| found.iter().any(|s| joint_distance(s, want) < 1e-6);
        let pi = std::f64::consts::PI;
        assert!(has(&q));
        assert!(has(&[q[0], q[1], q[2], q[3], q[4], q[5] + 2.0 * pi]));
        // The other wrist: axes 4 and 6 half a turn round, axis 5 negated.
        assert!(has(&[q[0], q[1], q[2], q[3] - pi, -q[4], q[5] + pi]));
        assert!(has(&[q[0], q[1], q[2], q[3] - pi, -q[4], q[5] - pi]));
    }
}
