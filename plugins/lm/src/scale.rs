//! The diagonal scaling D² of the damping term and of the step-size test.

use nalgebra::DMatrix;

use crate::settings::Scaling;

/// Floor of D² relative to its largest entry, so that a column of zeros still gets damped and
/// D stays invertible.
const FLOOR: f64 = 1e-12;

/// D² for one solve; [`Scale::update`] after every accepted point.
#[derive(Debug, Clone)]
pub(crate) struct Scale {
    scaling: Scaling,
    d2: Vec<f64>,
}

impl Scale {
    /// The scaling for the normal matrix `jtj` at the start point.
    pub(crate) fn new(scaling: Scaling, jtj: &DMatrix<f64>) -> Self {
        let mut scale = Scale {
            scaling,
            d2: vec![0.0; jtj.ncols()],
        };
        scale.update(jtj);
        scale
    }

    /// Takes the diagonal of a new point's JᵀJ into account.
    pub(crate) fn update(&mut self, jtj: &DMatrix<f64>) {
        let diagonal = (0..jtj.ncols()).map(|i| jtj[(i, i)]);
        match self.scaling {
            Scaling::Identity => self.d2.fill(1.0),
            Scaling::Marquardt => {
                for (d, c) in self.d2.iter_mut().zip(diagonal) {
                    *d = c;
                }
            }
            Scaling::More => {
                for (d, c) in self.d2.iter_mut().zip(diagonal) {
                    *d = d.max(c);
                }
            }
        }
        let largest = self.d2.iter().copied().fold(0.0, f64::max);
        let floor = if largest > 0.0 { FLOOR * largest } else { 1.0 };
        for d in self.d2.iter_mut() {
            *d = d.max(floor);
        }
    }

    /// The diagonal of D².
    pub(crate) fn squared(&self) -> &[f64] {
        &self.d2
    }

    /// The diagonal of D.
    pub(crate) fn diagonal(&self) -> Vec<f64> {
        self.d2.iter().map(|d| d.sqrt()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn more_keeps_the_running_maximum_and_marquardt_the_current() {
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![4.0, 1.0, 0.0]));
        let b = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 9.0, 0.0]));
        let mut more = Scale::new(Scaling::More, &a);
        more.update(&b);
        assert_eq!(more.squared(), &[4.0, 9.0, 9e-12]);
        let mut marquardt = Scale::new(Scaling::Marquardt, &a);
        marquardt.update(&b);
        assert_eq!(marquardt.squared(), &[1.0, 9.0, 9e-12]);
        assert_eq!(Scale::new(Scaling::Identity, &a).squared(), &[1.0; 3]);
        assert_eq!(more.diagonal()[1], 3.0);
    }
}
