//! Kinematic chains of elementary transforms: forward kinematics, analytic Jacobians,
//! inverse kinematics and identifiability. Pure math: no files, ports or plugins.
