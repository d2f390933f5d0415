//! How a supervisor is set up, and its bearer token.

use std::hash::{BuildHasher, Hasher};
use std::io::Read;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The environment variable that fixes the bearer token.
pub const TOKEN_ENV: &str = "STRATA_TOKEN";

/// Settings of a supervisor; [`Default`] gives the documented defaults.
#[derive(Clone, Debug)]
pub struct SupervisorConfig {
    /// The robots folder: `<robots_dir>/<robot>/<robot>.urdf` and
    /// `<robots_dir>/<robot>/behaviours/*.json` (default `robots`).
    pub robots_dir: PathBuf,
    /// Where the HTTP server listens (default `127.0.0.1:8080`; port 0 picks one).
    pub bind: SocketAddr,
    /// The bearer token of the write routes; `None` generates one at start
    /// (read it back with `SupervisorHandle::token`).
    pub token: Option<String>,
    /// Whether read routes are open (no token) to loopback clients (default
    /// `true`); otherwise every `/v1` route needs the token.
    pub open_reads: bool,
    /// How long a query to a controller may take before a 504 (default 2 s).
    pub query_timeout: Duration,
    /// How long the controller may take to answer a policy's goals (the
    /// `actions` query of `halt` and `retreat`) before the `policy` event
    /// says they were not applied (default 500 ms).
    pub action_timeout: Duration,
    /// How long a request (other than the event stream) may take before a
    /// 408 (default 10 s).
    pub request_timeout: Duration,
    /// Largest request body (bytes) before a 413 (default 256 KiB).
    pub body_limit: usize,
    /// Most HTTP connections open at once (default 256, at least 1); a
    /// connection beyond it waits, unanswered, in the listening socket's
    /// queue until one of the open ones closes.
    pub max_connections: usize,
    /// How many of the latest events `GET /v1/events` can replay to a
    /// client that resumes with `Last-Event-ID` (default 4096).
    pub event_log: usize,
    /// How often an idle event stream sends a keep-alive comment (default 15 s).
    pub sse_keep_alive: Duration,
    /// Where behaviours added over HTTP are kept, as
    /// `<state_dir>/behaviours/<robot>/<name>.json` (written atomically and
    /// synced before the 201), and read back at start like the robots'
    /// libraries; `None` (the default) keeps them in memory only.
    pub state_dir: Option<PathBuf>,
    /// Serve HTTPS with this certificate and key (`None`, the default:
    /// plain HTTP, for loopback).
    pub tls: Option<crate::TlsIdentity>,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            robots_dir: PathBuf::from("robots"),
            bind: SocketAddr::from(([127, 0, 0, 1], 8080)),
            token: None,
            open_reads: true,
            query_timeout: Duration::from_secs(2),
            action_timeout: Duration::from_millis(500),
            request_timeout: Duration::from_secs(10),
            body_limit: 256 * 1024,
            max_connections: 256,
            event_log: 4096,
            sse_keep_alive: Duration::from_secs(15),
            state_dir: None,
            tls: None,
        }
    }
}

impl SupervisorConfig {
    /// The defaults with the token of `STRATA_TOKEN` when it is set and not empty.
    pub fn from_env() -> Self {
        SupervisorConfig {
            token: std::env::var(TOKEN_ENV).ok().filter(|t| !t.is_empty()),
            ..SupervisorConfig::default()
        }
    }
}

/// A fresh token: 128 bits from `/dev/urandom` as hex, or (where it cannot
/// be read) std's randomly keyed hasher over the time and the process id.
pub(crate) fn generate_token() -> String {
    let mut bytes = [0u8; 16];
    let read = std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut bytes));
    if read.is_err() {
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        for (i, chunk) in bytes.chunks_mut(8).enumerate() {
            let mut h = std::collections::hash_map::RandomState::new().build_hasher();
            h.write_u128(nanos);
            h.write_u32(std::process::id());
            h.write_usize(i);
            chunk.copy_from_slice(&h.finish().to_le_bytes());
        }
    }
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_tokens_are_32_hex_digits_and_differ() {
        let (a, b) = (generate_token(), generate_token());
        assert_eq!(a.len(), 32);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }
}
