//! Pose-redefinition compensator (Eq. 7 of Ginani & Motta)
