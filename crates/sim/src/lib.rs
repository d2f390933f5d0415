//! strata-sim (in progress)
