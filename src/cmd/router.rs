//! `strata router --config FILE`: a Zenoh router (the zenoh crate in router
//! mode) for the hosts of a deployment, with that file's transports and
//! access control; stock `zenohd` 1.10 runs the same file.

use std::path::PathBuf;

use clap::Args;

use crate::cmd::net;
use crate::error::CliError;

/// `strata router`.
#[derive(Debug, Args)]
pub struct RouterArgs {
    /// The router's Zenoh configuration (JSON5), e.g. the `router.json5` of
    /// `strata deploy init`. Its `mode` must be `router` or unset.
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Endpoints to listen on instead of the file's (repeatable).
    #[arg(long = "listen", value_name = "ENDPOINT")]
    listen: Vec<String>,
}

/// Runs the router until ctrl-c.
pub fn run(args: RouterArgs) -> Result<(), CliError> {
    let config = router_config(&args)?;
    let listen = config
        .get_json("listen/endpoints")
        .unwrap_or_else(|_| "[]".to_string());
    net::block_on(async move {
        let session = zenoh::open(config)
            .await
            .map_err(|e| CliError::Service(format!("cannot start the router: {e}")))?;
        eprintln!(
            "strata router: {} listening on {listen} (ctrl-c stops)",
            session.zid()
        );
        net::ctrl_c().await;
        session
            .close()
            .await
            .map_err(|e| CliError::Service(format!("router: {e}")))
    })
}

/// The file's configuration in router mode, Strata's message bound added
/// when the file leaves Zenoh's default.
fn router_config(args: &RouterArgs) -> Result<zenoh::Config, CliError> {
    let bad = |e: String| CliError::Input(format!("{}: {e}", args.config.display()));
    let mut config = strata_controller::zenoh_config(&args.listen, &[], Some(&args.config))
        .map_err(|e| bad(e.to_string()))?;
    match config.get_json("mode").ok().as_deref() {
        None | Some("null") | Some("\"router\"") => {}
        Some(mode) => return Err(bad(format!("mode is {mode}, a router's is \"router\""))),
    }
    config
        .insert_json5("mode", "\"router\"")
        .map_err(|e| bad(e.to_string()))?;
    Ok(config)
}
