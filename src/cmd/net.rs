//! What the networked commands share: the robots folder, the Zenoh session
//! options and the async runtime.

use std::future::Future;
use std::path::PathBuf;

use clap::Args;
use strata_schemas::keys::Id;

use crate::error::CliError;

/// The Zenoh endpoint `strata up` listens on and the clients connect to.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// What the clients (simulator, supervisor, teleop, watch) listen on by
/// default besides connecting to [`DEFAULT_ENDPOINT`]: a port of their own,
/// so that Zenoh's gossip can connect every peer to every other directly.
pub const ANY_PORT: &str = "tcp/127.0.0.1:0";

/// Zenoh session options: peer mode, multicast scouting off, explicit
/// endpoints; `--zenoh-config` for a router or any other deployment.
#[derive(Debug, Clone, Args)]
pub struct ZenohArgs {
    /// Endpoints to listen on (repeatable), e.g. `tcp/127.0.0.1:7447`.
    #[arg(long = "zenoh-listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Endpoints to connect to (repeatable), e.g. a router's `tcp/10.0.0.2:7447`.
    #[arg(long = "zenoh-connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) used as it is; the endpoints given
    /// above are added to it.
    #[arg(long = "zenoh-config", value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl ZenohArgs {
    /// Opens the session; `default_listen` / `default_connect` apply when
    /// neither endpoints nor a file are given.
    pub async fn open(
        &self,
        default_listen: &[&str],
        default_connect: &[&str],
    ) -> Result<zenoh::Session, CliError> {
        let owned = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let defaults = self.listen.is_empty() && self.connect.is_empty() && self.config.is_none();
        let (listen, connect) = if defaults {
            (owned(default_listen), owned(default_connect))
        } else {
            (self.listen.clone(), self.connect.clone())
        };
        let config = strata_controller::zenoh_config(&listen, &connect, self.config.as_deref())
            .map_err(|e| CliError::Input(format!("zenoh configuration: {e}")))?;
        zenoh::open(config)
            .await
            .map_err(|e| CliError::Service(format!("cannot open the Zenoh session: {e}")))
    }
}

/// `--robot ID`: a robot id, also its folder name under `--robots`.
pub fn robot_id(text: &str) -> Result<Id, CliError> {
    Id::new(text).map_err(|e| CliError::Input(format!("--robot {text:?}: {}", e.message)))
}

/// Runs `future` on a multi-threaded tokio runtime (Zenoh needs one).
pub fn block_on<T>(future: impl Future<Output = Result<T, CliError>>) -> Result<T, CliError> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Service(format!("cannot start the async runtime: {e}")))?
        .block_on(future)
}

/// Resolves when ctrl-c is pressed (or never, if the signal cannot be
/// installed).
pub async fn ctrl_c() {
    if tokio::signal::ctrl_c().await.is_err() {
        std::future::pending::<()>().await;
    }
}
