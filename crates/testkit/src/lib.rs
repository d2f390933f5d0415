//! # strata-testkit
//!
//! What Strata's tests and benchmarks share, in one place, so that no test
//! crate writes its scaffolding again. Test and bench support only: a
//! dev-dependency of the crates whose tests use it, never a dependency of a
//! library.
//!
//! - [`robots`]: the robots of `robots/` (JVRC-1 with its collision model,
//!   planar3, xArm 7) and JVRC-1's standing configuration;
//! - [`reference`]: the JVRC-1 reference hierarchy, its states and its
//!   obstacle (what the benchmarks time and the golden test records);
//! - [`published`]: robot descriptions we do not ship (Talos, G1, Panda,
//!   JVRC-1's meshes), fetched from pinned PyPI packages once per machine;
//! - [`levels`]: builders for the levels the control tests repeat (feet,
//!   CoM balance, hand tasks, posture, the standing hierarchy).
//!
//! ## Features
//! - `net`: Zenoh test sessions on `tcp/127.0.0.1:0` with the chosen port
//!   read back, and key builders. Off by default, so that the math crates'
//!   tests do not build the network stack.
#![warn(missing_docs)]

pub mod levels;
pub mod published;
pub mod reference;
pub mod robots;

pub use robots::{jvrc1, planar3, standing, xarm7};

#[cfg(feature = "net")]
pub mod net;
