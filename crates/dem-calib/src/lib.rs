//! dem-calib (under construction).
