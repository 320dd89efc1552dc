//! KRL's Status and Turn (`S`, `T`) of a `POS` or `E6POS`: the shoulder, elbow and wrist bits
//! and the signs of the six axes, read on a six-axis arm.

use crate::configuration::{ArmPose, Notation, has_sign};

/// A KRL configuration: Status bits (shoulder, elbow, wrist) and Turn bits (axis signs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatusTurn {
    /// `S`: bit 0 overhead area, bit 1 A3 ≥ φ, bit 2 A5 < 0.
    pub status: u32,
    /// `T`: bit k set when axis k + 1 is below 0°.
    pub turn: u32,
}

impl std::fmt::Display for StatusTurn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "S 'B{:03b}', T 'B{:06b}'", self.status, self.turn)
    }
}

impl Notation for StatusTurn {
    /// `S …,T …[,E1 …]` as the KRL format keeps it: `S 'B010'`, `S 2` or `S 'H02'`; `None`
    /// without `S` and `T` (a `FRAME`, or a `POS` that gives neither).
    fn parse(text: &str) -> Result<Option<StatusTurn>, String> {
        let mut status = None;
        let mut turn = None;
        for field in text.split(',') {
            let field = field.trim();
            let Some((name, value)) = field.split_once(char::is_whitespace) else {
                continue;
            };
            let slot = if name.eq_ignore_ascii_case("S") {
                &mut status
            } else if name.eq_ignore_ascii_case("T") {
                &mut turn
            } else {
                continue;
            };
            *slot = Some(integer(value.trim()).ok_or_else(|| {
                format!("`{field}`: expected a whole number, 'B…' (binary) or 'H…' (hex)")
            })?);
        }
        match (status, turn) {
            (None, None) => Ok(None),
            (Some(status), Some(turn)) => Ok(Some(StatusTurn { status, turn })),
            _ => Err(format!("`{text}`: S and T go together")),
        }
    }

    fn of(pose: &ArmPose) -> StatusTurn {
        let mut turn = 0;
        for (k, q) in pose.axes.iter().enumerate() {
            if *q < 0.0 {
                turn |= 1 << k;
            }
        }
        StatusTurn {
            status: u32::from(pose.shoulder_behind)
                | u32::from(pose.elbow_as_at_zero) << 1
                | u32::from(pose.wrist_negative) << 2,
            turn,
        }
    }

    /// The shoulder and elbow bits exactly, the axis signs within the boundary tolerance.
    fn matches(&self, pose: &ArmPose) -> bool {
        let StatusTurn { status, turn } = *self;
        pose.shoulder_behind == (status & 1 != 0)
            && pose.elbow_as_at_zero == (status & 2 != 0)
            && has_sign(pose.axes[4], status & 4 != 0)
            && (0..6).all(|k| has_sign(pose.axes[k], turn & (1 << k) != 0))
    }
}

/// A KRL integer: decimal, or quoted binary `'B…'` or hex `'H…'`.
fn integer(value: &str) -> Option<u32> {
    let quoted = value.strip_prefix('\'').and_then(|v| v.strip_suffix('\''));
    match quoted {
        Some(q) => {
            let (radix, digits) = match q.chars().next()? {
                'B' | 'b' => (2, &q[1..]),
                'H' | 'h' => (16, &q[1..]),
                _ => return None,
            };
            u32::from_str_radix(digits, radix).ok()
        }
        None => value.parse().ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_and_turn_are_read_in_decimal_binary_and_hex() {
        assert_eq!(
            StatusTurn::parse("S 'B010',T 'B100010',E1 0.0"),
            Ok(Some(StatusTurn {
                status: 2,
                turn: 34
            }))
        );
        assert_eq!(
            StatusTurn::parse("S 6,T 'H21'"),
            Ok(Some(StatusTurn {
                status: 6,
                turn: 33
            }))
        );
        assert_eq!(StatusTurn::parse(""), Ok(None));
        let err = StatusTurn::parse("S 'B01x',T 2").unwrap_err();
        assert!(err.contains("`S 'B01x'`: expected a whole number"), "{err}");
        let err = StatusTurn::parse("S 2").unwrap_err();
        assert!(err.contains("S and T go together"), "{err}");
    }
}
