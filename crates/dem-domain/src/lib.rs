//! dem-domain (under construction).
