#!/usr/bin/env bash
# Builds the C# client of examples/csharp: the native library (Rust, over the zenoh crate), the C#
# library Kinescore.dll and the console example kinescore-example.exe (Mono's mcs), and lays out the
# Unity package com.kinescore.client beside them. Every step is cached: cargo rebuilds what changed,
# mcs runs only when a source is newer than its output.
#
#     scripts/build_csharp.sh            # then: mono ~/.cache/kinescore/csharp/kinescore-example.exe --connect tcp/127.0.0.1:7447
#
# KINESCORE_CSHARP_OUT (default ~/.cache/kinescore/csharp) is where the outputs go; KINESCORE_RUST_TARGET
# (default ~/.cache/kinescore/rust-target) is cargo's target directory, shared with examples/rust_client
# so that the compiled zenoh crates are reused (a cold zenoh build takes 10-30 min on 2 cores).
# Needs cargo and Mono's compiler: apt-get install -y --no-install-recommends mono-mcs mono-runtime
set -euo pipefail

REPO="$(cd "$(dirname "$0")/.." && pwd)"
SRC="$REPO/examples/csharp"
OUT="${KINESCORE_CSHARP_OUT:-$HOME/.cache/kinescore/csharp}"
export CARGO_TARGET_DIR="${KINESCORE_RUST_TARGET:-$HOME/.cache/kinescore/rust-target}"

for tool in cargo mcs; do
    if ! command -v "$tool" >/dev/null; then
        case "$tool" in
            cargo) echo "build_csharp: cargo is missing (install Rust: https://rustup.rs)" >&2 ;;
            mcs) echo "build_csharp: Mono's C# compiler mcs is missing: apt-get install -y --no-install-recommends mono-mcs mono-runtime (7 MB; or mono-complete, 66 MB)" >&2 ;;
        esac
        exit 3
    fi
done
mkdir -p "$OUT"
started=$SECONDS

step() { echo "build_csharp: [$1] $2 ($((SECONDS - started)) s)" >&2; }

# The shared library's file name on this platform.
case "$(uname -s)" in
    Linux) native=libkinescore_native.so; platform=Linux/x86_64 ;;
    Darwin) native=libkinescore_native.dylib; platform=macOS ;;
    *) native=kinescore_native.dll; platform=Windows/x86_64 ;;
esac

step 1/4 "native library: cargo build --release in examples/csharp/native, target $CARGO_TARGET_DIR (zenoh's first build: 10-30 min)"
(cd "$SRC/native" && cargo build --release --locked)
install -m 0755 -C "$CARGO_TARGET_DIR/release/$native" "$OUT/$native"

# Whether OUTPUT is missing or older than one of the FILEs after it.
stale() {
    local output="$1"
    shift
    [[ ! -f "$output" ]] || [[ -n "$(find "$@" -newer "$output")" ]]
}

mcs_compile() { mcs -nologo -warnaserror -langversion:7 -optimize+ "$@"; }

step 2/4 "C# library Kinescore.dll (mcs)"
if stale "$OUT/Kinescore.dll" "$SRC"/Kinescore/*.cs; then
    mcs_compile -target:library -out:"$OUT/Kinescore.dll" "$SRC"/Kinescore/*.cs
    echo "build_csharp:     compiled Kinescore.dll" >&2
else
    echo "build_csharp:     Kinescore.dll is up to date" >&2
fi

step 3/4 "console example kinescore-example.exe (mcs)"
if stale "$OUT/kinescore-example.exe" "$SRC/Example/Program.cs" "$OUT/Kinescore.dll"; then
    mcs_compile -target:exe -r:"$OUT/Kinescore.dll" -r:System.Numerics.dll -out:"$OUT/kinescore-example.exe" "$SRC/Example/Program.cs"
    echo "build_csharp:     compiled kinescore-example.exe" >&2
else
    echo "build_csharp:     kinescore-example.exe is up to date" >&2
fi

step 4/4 "Unity package layout in $OUT/unity/com.kinescore.client"
package="$OUT/unity/com.kinescore.client"
rm -rf "$package"
mkdir -p "$package/Runtime" "$package/Plugins/$platform" "$package/Samples~/Listener"
cp "$SRC/unity/package.json" "$package/"
cp "$SRC/unity/Kinescore.Runtime.asmdef" "$SRC"/Kinescore/*.cs "$package/Runtime/"
cp "$SRC/unity/KinescoreListener.cs" "$package/Samples~/Listener/"
cp "$OUT/$native" "$package/Plugins/$platform/"

step done "outputs in $OUT"
echo "$OUT/kinescore-example.exe"
