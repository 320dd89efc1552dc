//! The error that crosses the plugin boundary: a kind plus a message.

use abi_stable::{StableAbi, std_types::RString};

use crate::Error;

/// Which [`crate::Error`] variant a [`PluginError`] carries.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// [`Error::Config`].
    Config,
    /// [`Error::Invalid`].
    Invalid,
    /// [`Error::Device`].
    Device,
    /// [`Error::Numerical`].
    Numerical,
    /// [`Error::Panic`].
    Panic,
    /// [`Error::Other`].
    Other,
}

/// [`crate::Error`] in FFI-safe form. Converting either way keeps kind and message exactly.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct PluginError {
    /// The error variant.
    pub kind: ErrorKind,
    /// The variant's message (without the `Display` prefix such as `invalid configuration: `).
    pub message: RString,
}

impl From<Error> for PluginError {
    fn from(error: Error) -> Self {
        let (kind, message) = match error {
            Error::Config(m) => (ErrorKind::Config, m),
            Error::Invalid(m) => (ErrorKind::Invalid, m),
            Error::Device(m) => (ErrorKind::Device, m),
            Error::Numerical(m) => (ErrorKind::Numerical, m),
            Error::Panic(m) => (ErrorKind::Panic, m),
            Error::Other(m) => (ErrorKind::Other, m),
        };
        PluginError {
            kind,
            message: message.into(),
        }
    }
}

impl From<PluginError> for Error {
    fn from(error: PluginError) -> Self {
        let message = error.message.into_string();
        match error.kind {
            ErrorKind::Config => Error::Config(message),
            ErrorKind::Invalid => Error::Invalid(message),
            ErrorKind::Device => Error::Device(message),
            ErrorKind::Numerical => Error::Numerical(message),
            ErrorKind::Panic => Error::Panic(message),
            ErrorKind::Other => Error::Other(message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_round_trips_with_its_message() {
        let errors = [
            Error::Config("a".into()),
            Error::Invalid("b".into()),
            Error::Device("c".into()),
            Error::Numerical("d".into()),
            Error::Panic("e".into()),
            Error::Other("f with ünïcode".into()),
        ];
        for error in errors {
            let ffi = PluginError::from(error.clone());
            assert_eq!(Error::from(ffi), error);
        }
    }
}
