//! Zenoh test sessions on loopback, the bounds of every wait, key builders
//! and the wire messages fake controllers publish (feature `net`).
//!
//! A listener opens on `tcp/127.0.0.1:0` and the port the system gave it is
//! read back from the session ([`endpoint`]), as Zenoh's own tests do
//! (`commons/zenoh-test`): no port is bound, dropped and hoped to be free
//! again. Every await of a test is bounded ([`within`], [`bounded`]).
//!
//! ```no_run
//! # async fn run() {
//! use strata_testkit::net::{self, RobotKeys};
//! let (listener, connector) = net::pair().await;
//! let keys = RobotKeys::new("jvrc1");
//! net::within(connector.put(keys.goal("right_hand"), r#"{"position":[0.3,-0.2,0.9]}"#))
//!     .await
//!     .unwrap();
//! # drop(listener);
//! # }
//! ```

mod keys;
mod messages;
mod session;
mod timeout;

pub use keys::RobotKeys;
pub use messages::task_state;
pub use session::{
    ANY_PORT, config, connected_peer, endpoint, free_port, listening_peer, lonely_peer, pair,
};
pub use timeout::{SYSTEM_TIMEOUT, TIMEOUT, bounded, within};
