//! ABB IRB2000 robot model (Table 1) and its ARAP/ADLP10 controller link

pub mod model;
