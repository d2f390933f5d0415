//! strata-schemas (in progress)
