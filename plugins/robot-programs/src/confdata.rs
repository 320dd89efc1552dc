//! RAPID's `confdata` `[cf1, cf4, cf6, cfx]`: the quadrants of axes 1, 4 and 6 and the
//! configuration number cfx (shoulder 4, elbow 2, wrist 1), read on a six-axis arm.

use crate::configuration::{ArmPose, Notation, has_sign, in_quadrant, quadrant};

/// A RAPID configuration: quadrants of axes 1, 4, 6 and the configuration number cfx (0–7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Confdata {
    /// Quadrant of axis 1.
    pub cf1: i64,
    /// Quadrant of axis 4.
    pub cf4: i64,
    /// Quadrant of axis 6.
    pub cf6: i64,
    /// Shoulder (4), elbow (2) and wrist (1) bits.
    pub cfx: i64,
}

impl std::fmt::Display for Confdata {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Confdata { cf1, cf4, cf6, cfx } = self;
        write!(f, "[{cf1},{cf4},{cf6},{cfx}]")
    }
}

impl Notation for Confdata {
    /// `[cf1,cf4,cf6,cfx],[eax…]` as the RAPID format keeps a target's configuration.
    fn parse(text: &str) -> Result<Option<Confdata>, String> {
        let inner = text
            .trim()
            .strip_prefix('[')
            .and_then(|t| t.split(']').next())
            .ok_or_else(|| format!("configuration `{text}`: expected [cf1, cf4, cf6, cfx]"))?;
        let numbers: Vec<i64> = inner
            .split(',')
            .map(|v| {
                let v = v.trim();
                v.parse::<i64>().ok().or_else(|| {
                    v.parse::<f64>()
                        .ok()
                        .filter(|x| x.fract() == 0.0)
                        .map(|x| x as i64)
                })
            })
            .collect::<Option<_>>()
            .ok_or_else(|| format!("configuration [{inner}]: expected 4 whole numbers"))?;
        let [cf1, cf4, cf6, cfx] = numbers[..] else {
            return Err(format!(
                "configuration [{inner}]: expected 4 numbers cf1, cf4, cf6, cfx, found {}",
                numbers.len()
            ));
        };
        if !(0..=7).contains(&cfx) {
            return Err(format!("configuration [{inner}]: cfx {cfx} is not 0 to 7"));
        }
        Ok(Some(Confdata { cf1, cf4, cf6, cfx }))
    }

    fn of(pose: &ArmPose) -> Confdata {
        Confdata {
            cf1: quadrant(pose.axes[0]),
            cf4: quadrant(pose.axes[3]),
            cf6: quadrant(pose.axes[5]),
            cfx: 4 * i64::from(pose.shoulder_behind)
                + 2 * i64::from(!pose.elbow_as_at_zero)
                + i64::from(pose.wrist_negative),
        }
    }

    /// The shoulder and elbow bits exactly, quadrants and the sign of axis 5 within the
    /// boundary tolerance.
    fn matches(&self, pose: &ArmPose) -> bool {
        let Confdata { cf1, cf4, cf6, cfx } = *self;
        in_quadrant(pose.axes[0], cf1)
            && in_quadrant(pose.axes[3], cf4)
            && in_quadrant(pose.axes[5], cf6)
            && pose.shoulder_behind == (cfx & 4 != 0)
            && pose.elbow_as_at_zero == (cfx & 2 == 0)
            && has_sign(pose.axes[4], cfx & 1 != 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confdata_is_read_and_refused_with_what_is_wrong() {
        assert_eq!(
            Confdata::parse("[-1,0,-1,1],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]"),
            Ok(Some(Confdata {
                cf1: -1,
                cf4: 0,
                cf6: -1,
                cfx: 1
            }))
        );
        let err = Confdata::parse("[0,0,0,9],[9E9]").unwrap_err();
        assert!(err.contains("cfx 9 is not 0 to 7"), "{err}");
        let err = Confdata::parse("[0,0,0],[9E9]").unwrap_err();
        assert!(
            err.contains("expected 4 numbers cf1, cf4, cf6, cfx, found 3"),
            "{err}"
        );
        let err = Confdata::parse("[0,a,0,0]").unwrap_err();
        assert!(err.contains("expected 4 whole numbers"), "{err}");
    }
}
