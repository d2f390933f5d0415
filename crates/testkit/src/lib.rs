//! # strata-testkit
//!
//! What Strata's tests and benchmarks share, in one place, so that no test
//! crate writes its scaffolding again. Test and bench support only: a
//! dev-dependency of the crates whose tests use it, never a dependency of a
//! library.
//!
//! ## Features
//! - `net`: Zenoh test sessions on `tcp/127.0.0.1:0` with the chosen port
//!   read back, and key builders. Off by default, so that the math crates'
//!   tests do not build the network stack.
#![warn(missing_docs)]

#[cfg(feature = "net")]
pub mod net;
