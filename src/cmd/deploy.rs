//! `strata deploy init`: a deployment folder for hosts joined by a Zenoh
//! router over mutual TLS 1.3 (on Zenoh's QUIC link, or its TLS link), with
//! access control (`strata_deploy`).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use strata_deploy::{DEFAULT_ROUTER, DeployError, Host, InitOptions, Role, RouterEndpoint};

use crate::error::CliError;

/// `strata deploy <COMMAND>`.
#[derive(Debug, Args)]
pub struct DeployArgs {
    #[command(subcommand)]
    command: DeployCommand,
}

#[derive(Debug, Subcommand)]
enum DeployCommand {
    /// Write a certificate authority, a certificate and key per role, the
    /// router's configuration with the access-control policy, and a Zenoh
    /// client configuration per role.
    Init(InitArgs),
}

/// `strata deploy init --out DIR [...]`.
#[derive(Debug, Args)]
pub struct InitArgs {
    /// The deployment folder (made if missing; must be empty unless --force).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Where the router listens and every client connects: quic/HOST:PORT
    /// (UDP) or tls/HOST:PORT (TCP; Zenoh 1.10's TLS link can drop a busy
    /// link, see the README), HOST a DNS name or an IP address (named in the
    /// router's certificate).
    #[arg(long, value_name = "quic/HOST:PORT", default_value = DEFAULT_ROUTER)]
    router: String,
    /// A name (DNS or IP) the supervisor's HTTPS is reached at, written in
    /// https.pem (repeatable; default the router's host).
    #[arg(long = "http-host", value_name = "HOST")]
    http_hosts: Vec<String>,
    /// A robot id the policy covers (repeatable; default jvrc1).
    #[arg(long = "robot", value_name = "ID")]
    robots: Vec<String>,
    /// Replace the files of a folder that is not empty (its certificates
    /// and keys are lost).
    #[arg(long)]
    force: bool,
}

/// Runs `strata deploy <COMMAND>`.
pub fn run(args: DeployArgs) -> Result<(), CliError> {
    match args.command {
        DeployCommand::Init(args) => init(args),
    }
}

fn cli_error(e: DeployError) -> CliError {
    match &e {
        DeployError::Io { path, source } => CliError::WriteOutput {
            target: path.display().to_string(),
            message: source.to_string(),
        },
        _ if e.is_bad_input() => CliError::Input(e.to_string()),
        _ => CliError::Service(e.to_string()),
    }
}

fn init(args: InitArgs) -> Result<(), CliError> {
    let options = InitOptions {
        router: RouterEndpoint::parse(&args.router).map_err(cli_error)?,
        robots: strata_deploy::robots(&args.robots).map_err(cli_error)?,
        http_hosts: args
            .http_hosts
            .iter()
            .map(|h| Host::parse(h))
            .collect::<Result<_, _>>()
            .map_err(cli_error)?,
        out: args.out,
        force: args.force,
    };
    let deployment = strata_deploy::init(&options).map_err(cli_error)?;
    let robots: Vec<&str> = options.robots.iter().map(|r| r.as_str()).collect();
    println!(
        "strata deploy init: {} for router {} and robots {}",
        deployment.dir.display(),
        options.router,
        robots.join(", ")
    );
    for file in &deployment.files {
        let name = file.path.file_name().unwrap_or_default().to_string_lossy();
        let mode = if file.private { "  (mode 0600)" } else { "" };
        println!("  {name:<18} {}{mode}", file.what);
    }
    let dir = deployment.dir.display();
    println!("next steps:");
    let link = options.router.link;
    println!(
        "  router host: strata router --config {dir}/router.json5, or zenohd -c {dir}/router.json5 \
         (Zenoh 1.10 built with {}); open {} port {} to the other hosts",
        link.protocol(),
        link.carrier(),
        options.router.port
    );
    println!(
        "  each host:   copy ca.pem and its role's <role>.json5, <role>.pem and <role>.key \
         (roles: {}), keep the paths or edit them in the .json5",
        Role::ALL.map(Role::name).join(", ")
    );
    println!(
        "  run:         strata controller|simulator|supervisor|teleop|watch \
         --zenoh-config <role>.json5 (controller, driver, supervisor, operator, observer)"
    );
    println!(
        "  supervisor:  strata supervisor --http ADDR:PORT --tls-cert {dir}/https.pem --tls-key {dir}/https.key \
         (HTTPS for the names in https.pem; clients trust ca.pem)"
    );
    println!("  keep ca.key off the robots' hosts: whoever holds it can make any role");
    Ok(())
}
