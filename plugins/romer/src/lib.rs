//! ROMER measuring-arm reader
