//! What an acquired point is for: the vocabulary the plan, the journal, the plan file and the
//! stages share.

/// What an acquired point is for: the planned roles, and the three ways a validation target
/// is sent to the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// Used to identify the region's parameters.
    Calibration,
    /// Used only to evaluate the region's model (Eq. 8).
    HeldOut,
    /// A validation target sent as it is (nominal inverse kinematics).
    ValidationNominal,
    /// A validation target compensated by the linearised pose redefinition (Eq. 7).
    ValidationCompensated,
    /// A validation target compensated by the iterated pose redefinition.
    ValidationIterated,
    /// An ISO 9283 test pose sent as it is (nominal inverse kinematics).
    Iso9283Nominal,
    /// An ISO 9283 test pose compensated by pose redefinition (Eq. 7).
    Iso9283Compensated,
}

impl Role {
    /// Name used in files (`calibration`, `held-out`, `validation-nominal`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Calibration => "calibration",
            Role::HeldOut => "held-out",
            Role::ValidationNominal => "validation-nominal",
            Role::ValidationCompensated => "validation-compensated",
            Role::ValidationIterated => "validation-iterated",
            Role::Iso9283Nominal => "iso9283-nominal",
            Role::Iso9283Compensated => "iso9283-compensated",
        }
    }
}
