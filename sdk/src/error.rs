//! The error type shared by components and the host.

/// What went wrong in a component or in the SDK's own code.
///
/// The variants are deliberately coarse: they cross the plugin ABI as a kind plus a message,
/// so the message must say what happened, where, and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A component's settings (its TOML table) or other input were rejected.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A request that cannot be carried out (joint limit, unreachable pose, bad dimensions).
    #[error("invalid request: {0}")]
    Invalid(String),
    /// A device or controller did not answer, or answered wrongly, after the allowed retries.
    #[error("device: {0}")]
    Device(String),
    /// A numerical procedure failed (no convergence, singular system).
    #[error("numerical: {0}")]
    Numerical(String),
    /// A panic caught at the plugin boundary.
    #[error("plugin panicked: {0}")]
    Panic(String),
    /// Anything else.
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// The same error with `what` (where it happened) before its message: the kind is kept,
    /// so it still crosses the ABI as the same variant.
    pub fn context(self, what: impl std::fmt::Display) -> Error {
        let prefix = |m: String| format!("{what}: {m}");
        match self {
            Error::Config(m) => Error::Config(prefix(m)),
            Error::Invalid(m) => Error::Invalid(prefix(m)),
            Error::Device(m) => Error::Device(prefix(m)),
            Error::Numerical(m) => Error::Numerical(prefix(m)),
            Error::Panic(m) => Error::Panic(prefix(m)),
            Error::Other(m) => Error::Other(prefix(m)),
        }
    }
}

/// Result with the SDK's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_prefixes_the_message_and_keeps_the_kind() {
        let e = Error::Config("faults.seed: expected an integer".into()).context("ARAP simulator");
        assert_eq!(
            e,
            Error::Config("ARAP simulator: faults.seed: expected an integer".into())
        );
        assert_eq!(
            e.to_string(),
            "invalid configuration: ARAP simulator: faults.seed: expected an integer"
        );
    }
}
