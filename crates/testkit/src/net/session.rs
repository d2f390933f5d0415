//! Loopback Zenoh sessions: peer (or router) mode, multicast scouting off,
//! explicit endpoints; listeners on port 0 with the chosen port read back.

use zenoh::{Config, Session};

use super::timeout::within;

/// A loopback listen endpoint on a port the system chooses.
pub const ANY_PORT: &str = "tcp/127.0.0.1:0";

/// A loopback port free now, for a server that must be told its port
/// before it starts (another process, a TLS certificate naming it): the
/// listener that found it is closed before it returns.
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("a loopback port");
    l.local_addr().expect("the port's address").port()
}

/// A configuration in `mode` (`"peer"`, `"router"`, `"client"`) with
/// multicast scouting off, listening on `listen` and connecting to
/// `connect` (endpoints such as `tcp/127.0.0.1:7447`).
pub fn config(mode: &str, listen: &[String], connect: &[String]) -> Config {
    let mut c = Config::default();
    for (key, value) in [
        ("mode", serde_json::to_string(mode)),
        ("scouting/multicast/enabled", Ok("false".to_string())),
        ("listen/endpoints", serde_json::to_string(listen)),
        ("connect/endpoints", serde_json::to_string(connect)),
    ] {
        let value = value.expect("strings serialize");
        c.insert_json5(key, &value)
            .unwrap_or_else(|e| panic!("zenoh config {key} = {value}: {e}"));
    }
    c
}

/// The TCP endpoint `session` listens on, read back from the session (the
/// port the system chose for a listener on [`ANY_PORT`]).
pub async fn endpoint(session: &Session) -> String {
    within(session.info().locators())
        .await
        .into_iter()
        .map(|l| l.to_string())
        .find(|l| l.starts_with("tcp/"))
        .expect("the session listens on a TCP endpoint")
}

/// A peer listening on [`ANY_PORT`], connecting nowhere, and the endpoint
/// it was given.
pub async fn listening_peer() -> (Session, String) {
    let session = open(config("peer", &[ANY_PORT.to_string()], &[])).await;
    let endpoint = endpoint(&session).await;
    (session, endpoint)
}

/// A peer connecting to `endpoint` and listening nowhere.
pub async fn connected_peer(endpoint: &str) -> Session {
    open(config("peer", &[], &[endpoint.to_string()])).await
}

/// A peer with no endpoint at all: it sees nobody.
pub async fn lonely_peer() -> Session {
    open(config("peer", &[], &[])).await
}

/// Two peers on loopback: the first listens on a port of its own, the
/// second connects to it.
pub async fn pair() -> (Session, Session) {
    let (listener, endpoint) = listening_peer().await;
    (listener, connected_peer(&endpoint).await)
}

async fn open(config: Config) -> Session {
    within(zenoh::open(config))
        .await
        .expect("a zenoh session opens on loopback")
}
