//! dem-solve (under construction).
