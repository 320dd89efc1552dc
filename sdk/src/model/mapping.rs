//! The controller → model joint mapping: q_model = C·(s∘q_ctrl) + o.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Maps the joints a controller reports to the model's joints: `q_model = C·(s∘q_ctrl) + o`,
/// with a sign per joint s, a coupling matrix C (for parallelogram arms whose controller
/// reports q3 relative to the ground: row 3 = `[0, -1, 1, 0, …]`) and an offset o
/// (rad / mm, model units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointMapping {
    sign: Vec<f64>,
    offset: Vec<f64>,
    coupling: DMatrix<f64>,
    #[serde(skip)]
    inverse: DMatrix<f64>,
}

impl JointMapping {
    /// The identity mapping for `n` joints.
    pub fn identity(n: usize) -> Self {
        JointMapping {
            sign: vec![1.0; n],
            offset: vec![0.0; n],
            coupling: DMatrix::identity(n, n),
            inverse: DMatrix::identity(n, n),
        }
    }

    /// A mapping from signs (each ±1), offsets (rad / mm) and an n×n coupling matrix.
    /// Fails, saying why, when the sizes disagree, a sign is not ±1 or C is singular.
    pub fn new(sign: Vec<f64>, offset: Vec<f64>, coupling: DMatrix<f64>) -> Result<Self, String> {
        let n = sign.len();
        if offset.len() != n {
            return Err(format!("offset has {} values, sign has {n}", offset.len()));
        }
        if coupling.shape() != (n, n) {
            return Err(format!(
                "coupling is {}×{}, expected {n}×{n}",
                coupling.nrows(),
                coupling.ncols()
            ));
        }
        if let Some(i) = sign.iter().position(|s| s.abs() != 1.0) {
            return Err(format!(
                "sign of joint {} is {}, expected 1 or -1",
                i + 1,
                sign[i]
            ));
        }
        let inverse = coupling
            .clone()
            .try_inverse()
            .filter(|inv| inv.iter().all(|v| v.is_finite()))
            .ok_or_else(|| "coupling matrix is singular".to_owned())?;
        Ok(JointMapping {
            sign,
            offset,
            coupling,
            inverse,
        })
    }

    /// Number of joints.
    pub fn joint_count(&self) -> usize {
        self.sign.len()
    }

    /// Sign per controller joint.
    pub fn sign(&self) -> &[f64] {
        &self.sign
    }

    /// Offset per model joint (rad / mm).
    pub fn offset(&self) -> &[f64] {
        &self.offset
    }

    /// The coupling matrix C.
    pub fn coupling(&self) -> &DMatrix<f64> {
        &self.coupling
    }

    /// `true` when the mapping changes nothing.
    pub fn is_identity(&self) -> bool {
        let n = self.joint_count();
        self.sign.iter().all(|&s| s == 1.0)
            && self.offset.iter().all(|&o| o == 0.0)
            && self.coupling == DMatrix::identity(n, n)
    }

    /// Controller joints → model joints (rad / mm).
    ///
    /// # Panics
    /// When `q` does not have `joint_count()` values.
    pub fn to_model(&self, q: &[f64]) -> Vec<f64> {
        assert_eq!(q.len(), self.joint_count(), "joint vector length");
        let signed = DVector::from_iterator(q.len(), q.iter().zip(&self.sign).map(|(q, s)| q * s));
        let m = &self.coupling * signed;
        m.iter().zip(&self.offset).map(|(v, o)| v + o).collect()
    }

    /// Model joints → controller joints (rad / mm); the inverse of [`JointMapping::to_model`].
    ///
    /// # Panics
    /// When `q` does not have `joint_count()` values.
    pub fn to_controller(&self, q: &[f64]) -> Vec<f64> {
        assert_eq!(q.len(), self.joint_count(), "joint vector length");
        let shifted =
            DVector::from_iterator(q.len(), q.iter().zip(&self.offset).map(|(q, o)| q - o));
        let c = &self.inverse * shifted;
        c.iter().zip(&self.sign).map(|(v, s)| v * s).collect()
    }
}
