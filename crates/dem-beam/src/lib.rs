//! dem-beam
