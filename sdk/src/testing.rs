//! Test support: exercise components in-process, without building a dynamic library.
