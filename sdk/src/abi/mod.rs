//! The stable plugin ABI, on `abi_stable` 0.11. Plugin authors use [`crate::export_plugin!`]
//! and never touch these types directly.
