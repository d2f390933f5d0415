//! The Zenoh 1.10 configurations: the router's and one per role.

use std::path::Path;

use serde_json::{Value, json};

use crate::endpoint::RouterEndpoint;

/// Scouting off: a client finds the router from its `connect` endpoint
/// only, and nothing is announced on the network.
fn no_scouting() -> Value {
    json!({"multicast": {"enabled": false}, "gossip": {"enabled": false}})
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// The router's configuration: router mode, listening on `endpoint` over its
/// link only (QUIC or TLS, both TLS 1.3), every client authenticated by a
/// certificate of `ca` (`enable_mtls`), and `access_control`. Zenoh's QUIC
/// link reads the same `transport.link.tls` section as its TLS link.
pub fn router(
    endpoint: &RouterEndpoint,
    ca: &Path,
    cert: &Path,
    key: &Path,
    access_control: Value,
) -> Value {
    json!({
        "mode": "router",
        "listen": {"endpoints": [endpoint.to_string()]},
        "connect": {"endpoints": []},
        "scouting": no_scouting(),
        "transport": {"link": {
            "protocols": [endpoint.link.protocol()],
            "tls": {
                "root_ca_certificate": path(ca),
                "listen_private_key": path(key),
                "listen_certificate": path(cert),
                "enable_mtls": true,
                "connect_private_key": path(key),
                "connect_certificate": path(cert),
                "verify_name_on_connect": true,
            },
        }},
        "access_control": access_control,
    })
}

/// A role's configuration: client mode, connected to the router only over
/// the endpoint's link (the router's name checked against its certificate),
/// presenting the role's certificate, listening nowhere.
pub fn client(endpoint: &RouterEndpoint, ca: &Path, cert: &Path, key: &Path) -> Value {
    json!({
        "mode": "client",
        "connect": {"endpoints": [endpoint.to_string()]},
        "listen": {"endpoints": []},
        "scouting": no_scouting(),
        "transport": {"link": {
            "protocols": [endpoint.link.protocol()],
            "tls": {
                "root_ca_certificate": path(ca),
                "connect_private_key": path(key),
                "connect_certificate": path(cert),
                "enable_mtls": true,
                "verify_name_on_connect": true,
            },
        }},
    })
}

/// A configuration as a JSON5 file: a comment saying what it is, then the
/// JSON (which is JSON5).
pub fn json5(header: &str, config: &Value) -> String {
    let mut out = String::new();
    for line in header.lines() {
        out.push_str("// ");
        out.push_str(line);
        out.push('\n');
    }
    out.push_str(&serde_json::to_string_pretty(config).unwrap_or_default());
    out.push('\n');
    out
}
