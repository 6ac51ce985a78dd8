//! `router`: the project's Zenoh router for a deployment (docs/DEPLOYMENT.md), in place of
//! `zenohd`, which cannot be installed here. Router mode, configured from a zenoh JSON5 file
//! and listen flags (precedence in the library docs), with a liveliness token of its own
//! (`rearrange-router/<id>/alive`) so peers and tests see it come and go. Runs until
//! SIGTERM or Ctrl-C. Access-control denials are printed on stderr (`router::denials`).
//!
//! `router [--config zenoh.json5] [--listen tcp/0.0.0.0:7447 ...] [--id router]`

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use zenoh::Wait;

#[derive(Parser, Debug)]
#[command(
    name = "router",
    version,
    about = "Zenoh router for the rearrangement stack"
)]
struct Cli {
    /// A zenoh JSON5 config file (TLS, access control, timeouts, scouting).
    #[arg(long, visible_alias = "zenoh-config")]
    config: Option<PathBuf>,
    /// Endpoint(s) to listen on; replaces the file's `listen/endpoints`.
    #[arg(long)]
    listen: Vec<String>,
    /// Name in the liveliness key.
    #[arg(long, default_value = "router")]
    id: String,
}

fn run(cli: Cli) -> Result<(), String> {
    router::check_id(&cli.id)?;
    let config = router::config(cli.config.as_deref(), &cli.listen)?;
    router::denials::install()?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| format!("cannot start the router: {e}"))?;
    let _token = session
        .liveliness()
        .declare_token(router::alive_key(&cli.id))
        .wait()
        .map_err(|e| e.to_string())?;
    let listening = protocol::session::locators(&session);
    eprintln!("router: {} up on {listening:?}", cli.id);
    protocol::session::wait_for_termination()?;
    eprintln!("router: {} shutting down", cli.id);
    session.close().wait().map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("router: {e}");
            ExitCode::from(2)
        }
    }
}
