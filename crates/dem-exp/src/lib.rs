//! dem-exp (under construction).
