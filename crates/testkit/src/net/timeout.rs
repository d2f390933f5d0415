//! One set of bounds for the waits of every test.

use std::future::IntoFuture;
use std::time::Duration;

/// Bound of one await on loopback: a session opening, a declaration, a
/// reply, the next sample that matches.
pub const TIMEOUT: Duration = Duration::from_secs(20);

/// Bound of one wait on a whole system in a debug build (the end-to-end
/// tests: a controller starting and seen alive by the supervisor, a
/// behaviour settling, a policy reacting).
pub const SYSTEM_TIMEOUT: Duration = Duration::from_secs(90);

/// `future` under [`TIMEOUT`]; panics when it expires.
pub async fn within<T>(future: impl IntoFuture<Output = T>) -> T {
    bounded(TIMEOUT, "a future", future).await
}

/// `future` under `limit`; panics naming `what` when it expires.
pub async fn bounded<T>(limit: Duration, what: &str, future: impl IntoFuture<Output = T>) -> T {
    tokio::time::timeout(limit, future.into_future())
        .await
        .unwrap_or_else(|_| panic!("timed out after {limit:?} waiting for {what}"))
}
