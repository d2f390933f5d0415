//! strata-control (in progress)
