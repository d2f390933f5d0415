//! # strata-deploy
//!
//! What `strata deploy init` writes: a deployment folder for Strata nodes
//! on several hosts joined by one Zenoh router, over mutually
//! authenticated TLS 1.3 (Zenoh's QUIC link, or its TLS link: [`Link`]), with the router's access control deciding which role
//! may do what on which key. [`init`] writes, in [`InitOptions::out`]:
//!
//! | file | what |
//! |---|---|
//! | `ca.pem`, `ca.key` | the certificate authority ([`certs::CA_VALIDITY_DAYS`]) |
//! | `router.pem`, `router.key` | the router's certificate, named for the router's host |
//! | `router.json5` | the router's Zenoh configuration with the access-control policy |
//! | `<role>.pem`, `<role>.key` | one client certificate per [`Role`], its common name the role's name |
//! | `https.pem`, `https.key` | the supervisor's HTTPS certificate, named for [`InitOptions::http_hosts`] |
//! | `<role>.json5` | the role's Zenoh configuration: client mode, the router only |
//!
//! Keys are ECDSA P-256 (PKCS#8 PEM), written mode 0600. The policy is the
//! role matrix [`matrix::GRANTS`] for the robots of
//! [`InitOptions::robots`] ([`policy`] says how it becomes Zenoh rules).
//!
//! ## Limits
//! - Paths inside the `.json5` files are absolute (Zenoh reads them
//!   relative to its working directory, not to the file): moving the
//!   folder, or copying a role's files to another folder, means editing
//!   them or running `init` again there.
//! - The CA key stays in the folder; keep it off the robots' hosts.
//! - No revocation: a lost key means a new deployment (or a policy without
//!   that role's subject).
//! - The files open with any Zenoh 1.10 (`zenoh::Config::from_file`); a
//!   session over them needs Zenoh's `transport_quic` (or, for a `tls/`
//!   router, `transport_tls`) feature, both in Strata's build and in
//!   Zenoh's default features.

#![warn(missing_docs)]

pub mod certs;
pub mod config;
pub mod endpoint;
mod error;
pub mod matrix;
pub mod policy;
pub mod write;

use std::path::PathBuf;

use strata_schemas::keys::Id;
use time::OffsetDateTime;

pub use endpoint::{DEFAULT_ROUTER, Host, Link, RouterEndpoint};
pub use error::DeployError;
pub use matrix::Role;

/// The robot of a deployment when none is given.
pub const DEFAULT_ROBOT: &str = "jvrc1";

/// What to write.
#[derive(Clone, Debug)]
pub struct InitOptions {
    /// The deployment folder; made if missing.
    pub out: PathBuf,
    /// Where the router listens and the clients connect.
    pub router: RouterEndpoint,
    /// The robots the policy covers (at least one).
    pub robots: Vec<Id>,
    /// The names (DNS or IP) the supervisor's HTTPS is reached at; empty:
    /// the router's host.
    pub http_hosts: Vec<Host>,
    /// Replace the files of a folder that is not empty.
    pub force: bool,
}

/// One written file.
#[derive(Clone, Debug)]
pub struct Written {
    /// Its absolute path.
    pub path: PathBuf,
    /// What it is, for the summary.
    pub what: String,
    /// A private key (mode 0600).
    pub private: bool,
}

/// What [`init`] wrote.
#[derive(Clone, Debug)]
pub struct Deployment {
    /// The folder, absolute.
    pub dir: PathBuf,
    /// Every file, in the order written.
    pub files: Vec<Written>,
}

/// Validates robot ids (the key space's id rule); duplicates are dropped,
/// and no id at all gives [`DEFAULT_ROBOT`].
pub fn robots(ids: &[String]) -> Result<Vec<Id>, DeployError> {
    let mut out: Vec<Id> = Vec::new();
    for name in ids {
        let id = Id::new(name).map_err(|e| DeployError::InvalidRobot { message: e.message })?;
        if !out.contains(&id) {
            out.push(id);
        }
    }
    if out.is_empty() {
        out.push(
            Id::new(DEFAULT_ROBOT).map_err(|e| DeployError::InvalidRobot { message: e.message })?,
        );
    }
    Ok(out)
}

/// Collects the files as they are written.
struct Writer {
    dir: PathBuf,
    files: Vec<Written>,
}

impl Writer {
    fn put(
        &mut self,
        name: &str,
        contents: &str,
        what: String,
        private: bool,
    ) -> Result<PathBuf, DeployError> {
        let path = self.dir.join(name);
        write::file(&path, contents, private)?;
        self.files.push(Written {
            path: path.clone(),
            what,
            private,
        });
        Ok(path)
    }

    /// Writes `<stem>.pem` and `<stem>.key`; returns their paths.
    fn pair(
        &mut self,
        stem: &str,
        issued: &certs::Issued,
        what: &str,
    ) -> Result<(PathBuf, PathBuf), DeployError> {
        let cert = self.put(
            &format!("{stem}.pem"),
            &issued.cert_pem,
            format!("{what} certificate"),
            false,
        )?;
        let key = self.put(
            &format!("{stem}.key"),
            &issued.key_pem,
            format!("{what} private key"),
            true,
        )?;
        Ok((cert, key))
    }
}

/// Writes the deployment folder (see the crate docs). Refuses a folder
/// that is not empty unless [`InitOptions::force`]; a failure midway may
/// leave some files written.
pub fn init(options: &InitOptions) -> Result<Deployment, DeployError> {
    let dir = write::prepare(&options.out, options.force)?;
    let now = OffsetDateTime::now_utc();
    let mut w = Writer {
        dir,
        files: Vec::new(),
    };
    let ca = certs::Authority::new(now)?;
    let (ca_pem, _) = w.pair("ca", &ca.issued, "certificate authority")?;
    let router = ca.router(&options.router.host, now)?;
    let (cert, key) = w.pair("router", &router, "router")?;
    let header = router_header(options);
    let policy = policy::access_control(&options.robots);
    let router_config = config::router(&options.router, &ca_pem, &cert, &key, policy);
    w.put(
        "router.json5",
        &config::json5(&header, &router_config),
        "router configuration and access-control policy".into(),
        false,
    )?;
    for role in Role::ALL {
        let name = role.name();
        let issued = ca.client(name, now)?;
        let (cert, key) = w.pair(name, &issued, name)?;
        let header = format!(
            "Zenoh 1.10 client configuration of the '{name}' role, written by `strata deploy init`.\n\
             Connects to the router {} only; copy it with {name}.pem, {name}.key and ca.pem.",
            options.router
        );
        let client = config::client(&options.router, &ca_pem, &cert, &key);
        w.put(
            &format!("{name}.json5"),
            &config::json5(&header, &client),
            format!("{name} Zenoh configuration"),
            false,
        )?;
    }
    let hosts = if options.http_hosts.is_empty() {
        std::slice::from_ref(&options.router.host)
    } else {
        options.http_hosts.as_slice()
    };
    w.pair(
        "https",
        &ca.https(hosts, now)?,
        "supervisor's HTTPS (--tls-cert, --tls-key)",
    )?;
    Ok(Deployment {
        dir: w.dir,
        files: w.files,
    })
}

fn router_header(options: &InitOptions) -> String {
    let robots: Vec<&str> = options.robots.iter().map(Id::as_str).collect();
    format!(
        "Zenoh 1.10 router configuration written by `strata deploy init`: listens on {},\n\
         TLS with client certificates of ca.pem only; access control for the robots {}.\n\
         Run with `zenohd -c router.json5` (zenohd 1.10, built with TLS).",
        options.router,
        robots.join(", ")
    )
}
