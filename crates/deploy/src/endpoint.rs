//! The router's endpoint, `quic/HOST:PORT` or `tls/HOST:PORT`.

use std::fmt;
use std::net::IpAddr;

use crate::DeployError;

/// The router endpoint of [`crate::InitOptions::router`] when none is given.
pub const DEFAULT_ROUTER: &str = "quic/127.0.0.1:7447";

/// Longest DNS name (RFC 1035, without the final dot).
const MAX_DNS_NAME: usize = 253;
/// Longest DNS label.
const MAX_DNS_LABEL: usize = 63;

/// The router's host: what its certificate's subject alternative name is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Host {
    /// A DNS name (`router.lab`), lower-cased.
    Dns(String),
    /// An IPv4 or IPv6 address.
    Ip(IpAddr),
}

/// The Zenoh link that carries every session to the router: both are
/// TLS 1.3 with a certificate on each side, and the access control sees the
/// same common names on either.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Link {
    /// Zenoh's QUIC link (UDP): TLS 1.3 inside QUIC, each Zenoh priority
    /// on its own stream. The default.
    Quic,
    /// Zenoh's TLS link (TCP). Zenoh 1.10.2's TLS link reads and writes one
    /// rustls stream from two tasks at once; a write that lands while a
    /// read is decoding fails with "handshake not complete" and the link
    /// drops (the README's known limitations). Kept for networks that pass
    /// TCP only.
    Tls,
}

impl Link {
    /// The Zenoh locator's protocol: `quic` or `tls`.
    pub fn protocol(self) -> &'static str {
        match self {
            Link::Quic => "quic",
            Link::Tls => "tls",
        }
    }

    /// What carries it, whose port a firewall must pass: `UDP` or `TCP`.
    pub fn carrier(self) -> &'static str {
        match self {
            Link::Quic => "UDP",
            Link::Tls => "TCP",
        }
    }
}

/// `quic/HOST:PORT` or `tls/HOST:PORT`: where the router listens and every
/// client connects.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RouterEndpoint {
    /// The link every client uses.
    pub link: Link,
    /// The host, named in the router certificate.
    pub host: Host,
    /// The UDP (QUIC) or TCP (TLS) port (not 0: clients need a fixed one).
    pub port: u16,
}

impl RouterEndpoint {
    /// Parses `quic/HOST:PORT` or `tls/HOST:PORT`, HOST a DNS name, an IPv4
    /// address or an IPv6 address in brackets (`quic/[::1]:7447`).
    pub fn parse(value: &str) -> Result<RouterEndpoint, DeployError> {
        let bad = |reason: &str| DeployError::InvalidRouter {
            value: value.to_string(),
            reason: reason.to_string(),
        };
        let (link, rest) = if let Some(rest) = value.strip_prefix("quic/") {
            (Link::Quic, rest)
        } else if let Some(rest) = value.strip_prefix("tls/") {
            (Link::Tls, rest)
        } else {
            return Err(bad(
                "it must start with quic/ or tls/ (the router accepts TLS 1.3 only)",
            ));
        };
        let (host, port) = rest
            .rsplit_once(':')
            .ok_or_else(|| bad("no :PORT after the host"))?;
        let port: u16 = port
            .parse()
            .map_err(|_| bad("the port is not a number from 1 to 65535"))?;
        if port == 0 {
            return Err(bad(
                "the port must not be 0: clients connect to a fixed port",
            ));
        }
        let host = if let Some(v6) = host.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
            Host::Ip(IpAddr::V6(v6.parse().map_err(|_| {
                bad("the address in brackets is not an IPv6 address")
            })?))
        } else if let Ok(ip) = host.parse::<IpAddr>() {
            match ip {
                IpAddr::V4(_) => Host::Ip(ip),
                IpAddr::V6(_) => {
                    return Err(bad("write an IPv6 address in brackets: quic/[::1]:7447"));
                }
            }
        } else {
            Host::Dns(dns_name(host).map_err(|reason| bad(&reason))?)
        };
        Ok(RouterEndpoint { link, host, port })
    }
}

impl Host {
    /// Parses a host: a DNS name, an IPv4 or an IPv6 address (brackets
    /// optional).
    pub fn parse(value: &str) -> Result<Host, DeployError> {
        let bare = value
            .strip_prefix('[')
            .and_then(|h| h.strip_suffix(']'))
            .unwrap_or(value);
        if let Ok(ip) = bare.parse::<IpAddr>() {
            return Ok(Host::Ip(ip));
        }
        dns_name(value)
            .map(Host::Dns)
            .map_err(|reason| DeployError::InvalidHttpHost {
                value: value.to_string(),
                reason,
            })
    }
}

/// Checks a DNS name (letters, digits and `-` in dot-separated labels of
/// 1 to 63 characters, none starting or ending with `-`) and lower-cases it.
fn dns_name(host: &str) -> Result<String, String> {
    if host.is_empty() {
        return Err("the host is empty".into());
    }
    if host.len() > MAX_DNS_NAME {
        return Err(format!(
            "the host name is longer than {MAX_DNS_NAME} characters"
        ));
    }
    let all_digits_and_dots = host.bytes().all(|b| b.is_ascii_digit() || b == b'.');
    if all_digits_and_dots {
        return Err(format!("'{host}' is not an IPv4 address"));
    }
    for label in host.split('.') {
        let ok_chars = label
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-');
        if label.is_empty()
            || label.len() > MAX_DNS_LABEL
            || !ok_chars
            || label.starts_with('-')
            || label.ends_with('-')
        {
            return Err(format!(
                "'{host}' is not a DNS name or an IP address (labels of 1 to {MAX_DNS_LABEL} \
                 letters, digits and -, separated by dots)"
            ));
        }
    }
    Ok(host.to_ascii_lowercase())
}

impl fmt::Display for Host {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Host::Dns(name) => f.write_str(name),
            Host::Ip(IpAddr::V6(ip)) => write!(f, "[{ip}]"),
            Host::Ip(ip) => write!(f, "{ip}"),
        }
    }
}

impl fmt::Display for RouterEndpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}:{}", self.link.protocol(), self.host, self.port)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dns_ipv4_and_bracketed_ipv6_hosts_parse_and_print_back() {
        for value in [
            "quic/127.0.0.1:7447",
            "tls/127.0.0.1:7447",
            "tls/router.lab:7448",
            "quic/[::1]:7447",
        ] {
            assert_eq!(RouterEndpoint::parse(value).unwrap().to_string(), value);
        }
        let e = RouterEndpoint::parse("tls/Router.Lab:1").unwrap();
        assert_eq!(e.host, Host::Dns("router.lab".into()));
        assert_eq!(e.link, Link::Tls);
        let default = RouterEndpoint::parse(DEFAULT_ROUTER).unwrap();
        assert_eq!(default.link, Link::Quic);
    }

    #[test]
    fn other_protocols_missing_ports_and_malformed_hosts_are_refused() {
        for value in [
            "tcp/127.0.0.1:7447",
            "udp/127.0.0.1:7447",
            "quic/127.0.0.1",
            "tls/127.0.0.1",
            "tls/127.0.0.1:0",
            "tls/127.0.0.1:70000",
            "tls/::1:7447",
            "tls/[nope]:7447",
            "tls/300.1.1.1:7447",
            "tls/-bad.lab:7447",
            "tls/a_b:7447",
            "tls/:7447",
        ] {
            let err = RouterEndpoint::parse(value).unwrap_err();
            assert!(err.is_bad_input(), "{value}");
            assert!(err.to_string().contains(value), "{err}");
        }
    }
}
