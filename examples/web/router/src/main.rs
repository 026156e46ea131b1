//! A Zenoh router for kinescore's browser clients: zenoh 1.10.2 with the remote-api plugin
//! (`zenoh-plugin-remote-api` 1.10.2) linked in as a library. `kinescore serve` and `kinescore replay`
//! connect to it over TCP; a web page using `@eclipse-zenoh/zenoh-ts` connects to the plugin's
//! websocket. Linking the plugin statically means it is always built by the same rustc against the
//! same zenoh as the router, which a dynamic plugin loaded into a separately installed `zenohd`
//! must match exactly (or it fails to load, or crashes).
//!
//! Usage: kinescore-web-router [--config FILE.json5] [--listen ENDPOINT]... [--ws-port [IP:]PORT]
//! Command-line values replace the file's `listen/endpoints` and `plugins/remote_api/websocket_port`.

use std::process::ExitCode;

use zenoh::internal::plugins::PluginsManager;
use zenoh::internal::runtime::RuntimeBuilder;
use zenoh::Config;
use zenoh_plugin_remote_api::RemoteApiPlugin;
use zenoh_plugin_trait::Plugin;

const USAGE: &str =
    "usage: kinescore-web-router [--config FILE.json5] [--listen ENDPOINT]... [--ws-port [IP:]PORT]";

/// What the command line asks for, before it is merged into the Zenoh configuration.
#[derive(Default)]
struct Args {
    config: Option<String>,
    listen: Vec<String>,
    ws_port: Option<String>,
}

fn parse_args(mut argv: impl Iterator<Item = String>) -> Result<Args, String> {
    let mut args = Args::default();
    while let Some(flag) = argv.next() {
        let mut value = || {
            argv.next()
                .ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))
        };
        match flag.as_str() {
            "-c" | "--config" => args.config = Some(value()?),
            "-l" | "--listen" => args.listen.push(value()?),
            "--ws-port" => args.ws_port = Some(value()?),
            "-h" | "--help" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other:?}\n{USAGE}")),
        }
    }
    Ok(args)
}

/// The router's configuration: the file (or Zenoh's defaults), router mode, the remote-api plugin
/// section present (the plugin refuses to start without one), then the command-line overrides.
fn router_config(args: &Args) -> Result<Config, String> {
    let mut config = match &args.config {
        Some(path) => Config::from_file(path).map_err(|e| format!("config file {path}: {e}"))?,
        None => Config::default(),
    };
    let set = |config: &mut Config, key: &str, json5: &str| {
        config
            .insert_json5(key, json5)
            .map_err(|e| format!("config {key} = {json5}: {e}"))
    };
    set(&mut config, "mode", "\"router\"")?;
    if config.get_json("plugins/remote_api").is_err() {
        set(&mut config, "plugins/remote_api", "{}")?;
    }
    if !args.listen.is_empty() {
        let endpoints = json5_list(&args.listen);
        set(&mut config, "listen/endpoints", &endpoints)?;
    }
    if let Some(port) = &args.ws_port {
        set(
            &mut config,
            "plugins/remote_api/websocket_port",
            &format!("{port:?}"),
        )?;
    }
    Ok(config)
}

/// `["a", "b"]` for a list of endpoints (Rust's `{:?}` of a string is a valid JSON5 string).
fn json5_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|item| format!("{item:?}")).collect();
    format!("[{}]", quoted.join(", "))
}

async fn wait_for_shutdown() {
    let mut terminate = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .expect("installing a SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {},
        _ = terminate.recv() => {},
    }
}

#[tokio::main]
async fn main() -> ExitCode {
    zenoh::init_log_from_env_or("error");
    let args = match parse_args(std::env::args().skip(1)) {
        Ok(args) => args,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    let config = match router_config(&args) {
        Ok(config) => config,
        Err(message) => {
            eprintln!("kinescore-web-router: {message}");
            return ExitCode::from(2);
        }
    };
    let listen = config.get_json("listen/endpoints").unwrap_or_default();
    let websocket = config
        .get_json("plugins/remote_api/websocket_port")
        .unwrap_or_else(|_| "the plugin's default, [::]:10000".to_string());

    let mut plugins = PluginsManager::static_plugins_only();
    // Required: a router whose websocket did not start is of no use to a browser, so fail loudly.
    plugins.declare_static_plugin::<RemoteApiPlugin, &str>(RemoteApiPlugin::DEFAULT_NAME, true);
    let mut runtime = match RuntimeBuilder::new(config)
        .plugins_manager(plugins)
        .build()
        .await
    {
        Ok(runtime) => runtime,
        Err(e) => {
            eprintln!("kinescore-web-router: the Zenoh runtime did not build: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = runtime.start().await {
        eprintln!("kinescore-web-router: the Zenoh runtime did not start: {e}");
        return ExitCode::FAILURE;
    }
    eprintln!(
        "kinescore-web-router: zenoh {} with remote_api {}; listening on {listen} (zenoh), websocket on {websocket}",
        zenoh::GIT_VERSION,
        RemoteApiPlugin::PLUGIN_VERSION,
    );
    wait_for_shutdown().await;
    eprintln!("kinescore-web-router: stopping");
    if let Err(e) = runtime.close().await {
        eprintln!("kinescore-web-router: closing the runtime: {e}");
    }
    ExitCode::SUCCESS
}
