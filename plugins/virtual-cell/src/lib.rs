//! Simulated robot, controller and measuring device
