//! ARAP
