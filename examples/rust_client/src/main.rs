//! A kinescore game client in Rust, on the `zenoh` crate: subscribes to the repetitions and the status
//! of every session (`kinescore/session/*/rep`, `kinescore/session/*/status`), decodes their JSON with
//! serde and prints one score line per repetition — the same lines as examples/game_client.py.
//!
//!     cargo run --release -- --connect tcp/127.0.0.1:7447 [--sessions N]
//!
//! `--sessions N` exits after N sessions have finished (used by the test); otherwise Ctrl-C ends it.
//! The messages are described in docs/protocol.md.

use std::collections::BTreeMap;

use serde::Deserialize;

/// How long to wait, after the last awaited session finished, for repetitions still on their way.
const REP_GRACE_MS: u64 = 500;

/// `kinescore/session/{id}/rep`: one completed or partial repetition (only the fields shown here).
#[derive(Deserialize)]
struct Rep {
    session_id: String,
    index: u32,
    side: String,
    rom: BTreeMap<String, f64>,
    score: Option<f64>,
    partial: bool,
}

/// `kinescore/session/{id}/status`: where the session is.
#[derive(Deserialize)]
struct Status {
    session_id: String,
    state: String,
    reps_done: u32,
    reps_target: u32,
}

fn short(session_id: &str) -> &str {
    &session_id[..session_id.len().min(8)]
}

fn rep_line(rep: &Rep) -> String {
    let rom: Vec<String> = rep.rom.iter().map(|(name, deg)| format!("{name}={deg:.1}")).collect();
    let score = rep.score.map_or("-".to_string(), |s| format!("{s:.1}"));
    let partial = if rep.partial { "  partial" } else { "" };
    format!(
        "{}  rep {:>2}  {:<5}  score {:>5}  rom {}{}",
        short(&rep.session_id),
        rep.index,
        rep.side,
        score,
        rom.join(" "),
        partial
    )
}

fn status_line(status: &Status) -> String {
    format!(
        "{}  {}  {}/{} reps",
        short(&status.session_id),
        status.state,
        status.reps_done,
        status.reps_target
    )
}

struct Args {
    mode: String,
    connect: Vec<String>,
    sessions: Option<usize>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args { mode: "client".into(), connect: Vec::new(), sessions: None };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--connect" => args.connect.push(value()?),
            "--mode" => args.mode = value()?,
            "--sessions" => args.sessions = Some(value()?.parse().map_err(|e| format!("--sessions: {e}"))?),
            "-h" | "--help" => {
                println!("usage: kinescore-rust-client [--connect ENDPOINT]... [--mode client|peer] [--sessions N]");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if args.connect.is_empty() {
        args.connect.push("tcp/127.0.0.1:7447".into());
    }
    Ok(args)
}

#[tokio::main]
async fn main() -> Result<(), zenoh::Error> {
    let args = match parse_args() {
        Ok(args) => args,
        Err(e) => {
            eprintln!("kinescore-rust-client: {e}");
            std::process::exit(2)
        }
    };

    let mut config = zenoh::Config::default();
    config.insert_json5("mode", &serde_json::to_string(&args.mode)?)?;
    config.insert_json5("connect/endpoints", &serde_json::to_string(&args.connect)?)?;
    // The endpoints are explicit: no need to look for peers on the LAN.
    config.insert_json5("scouting/multicast/enabled", "false")?;
    let session = zenoh::open(config).await?;

    let reps = session.declare_subscriber("kinescore/session/*/rep").await?;
    let statuses = session.declare_subscriber("kinescore/session/*/status").await?;
    let mut last_state: BTreeMap<String, String> = BTreeMap::new();
    let mut finished = 0usize;
    eprintln!("kinescore-rust-client: listening on {}", args.connect.join(", "));

    loop {
        tokio::select! {
            // Reps first when both are ready (the service sends a session's last rep before its
            // "finished" status); one that arrives after the status is printed in the grace period below.
            biased;
            Ok(sample) = reps.recv_async() => {
                match serde_json::from_slice::<Rep>(&sample.payload().to_bytes()) {
                    Ok(rep) => println!("{}", rep_line(&rep)),
                    Err(e) => eprintln!("{}: cannot decode: {e}", sample.key_expr()),
                }
            }
            Ok(sample) = statuses.recv_async() => {
                let status: Status = match serde_json::from_slice(&sample.payload().to_bytes()) {
                    Ok(status) => status,
                    Err(e) => { eprintln!("{}: cannot decode: {e}", sample.key_expr()); continue; }
                };
                // Status comes regularly; print it only when the state changes.
                if last_state.get(&status.session_id) != Some(&status.state) {
                    println!("{}", status_line(&status));
                    last_state.insert(status.session_id.clone(), status.state.clone());
                    if status.state == "finished" {
                        finished += 1;
                        if args.sessions.is_some_and(|n| finished >= n) {
                            break;
                        }
                    }
                }
            }
        }
    }
    // The protocol orders each key's messages, not the two keys between them: a session's last rep
    // may arrive after its "finished" status. Print whatever reps come within a grace period.
    let grace = tokio::time::sleep(std::time::Duration::from_millis(REP_GRACE_MS));
    tokio::pin!(grace);
    loop {
        tokio::select! {
            _ = &mut grace => break,
            Ok(sample) = reps.recv_async() => {
                match serde_json::from_slice::<Rep>(&sample.payload().to_bytes()) {
                    Ok(rep) => println!("{}", rep_line(&rep)),
                    Err(e) => eprintln!("{}: cannot decode: {e}", sample.key_expr()),
                }
            }
        }
    }
    session.close().await?;
    Ok(())
}
