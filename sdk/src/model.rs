//! The robot-model description: the schema of `configs/robots/*.toml`.
