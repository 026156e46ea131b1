#!/usr/bin/env bash
# Builds kinescore-web-router (examples/web/router): a Zenoh 1.10.2 router with the remote-api plugin
# 1.10.2 linked in, for browser clients (zenoh-ts) and any other websocket client. Cached: cargo's
# target directory is ~/.cache/kinescore/rust-target (or $KINESCORE_RUST_TARGET), shared with
# examples/rust_client, so a second run only checks that nothing changed. Prints the binary's path
# on its last line.
#
# A cold build compiles zenoh with all its default transports (the plugin asks for them) and takes
# 25-40 min on a loaded 2-core machine (examples/web/README.md has the figures); cargo prints a line
# per crate as it goes.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
crate="$repo/examples/web/router"
target=${KINESCORE_RUST_TARGET:-$HOME/.cache/kinescore/rust-target}
binary="$target/release/kinescore-web-router"

if ! command -v cargo >/dev/null; then
    echo "build_router: cargo is not installed (https://rustup.rs); the web router cannot be built" >&2
    exit 3
fi
echo "build_router: zenoh 1.10.2 + zenoh-plugin-remote-api 1.10.2 with $(rustc --version) into $target" >&2
if [ ! -x "$binary" ]; then
    echo "build_router: no cached build: this is the cold build (25-40 min on 2 cores)" >&2
fi
started=$(date +%s)
CARGO_TARGET_DIR="$target" cargo build --release --locked --manifest-path "$crate/Cargo.toml" >&2
echo "build_router: done in $(( $(date +%s) - started )) s" >&2
echo "$binary"
