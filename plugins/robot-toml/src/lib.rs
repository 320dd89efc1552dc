//! Robot model served from any robot TOML file
