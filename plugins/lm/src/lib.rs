//! Levenberg-Marquardt solver (Eq. 6 of Ginani & Motta)
