#!/usr/bin/env bash
# Builds the browser client (examples/web) into examples/web/dist: npm ci from the pinned
# package-lock.json when node_modules is missing or older than the lock file, then the TypeScript
# check and the esbuild bundle when a source is newer than the bundle. Cached: a second run with
# nothing changed does neither. Prints the dist directory on its last line.
set -euo pipefail
web=$(cd "$(dirname "$0")/../examples/web" && pwd)
cd "$web"
if ! command -v npm >/dev/null; then
    echo "build_web: npm is not installed (Node.js 20 or later); the web client cannot be built" >&2
    exit 3
fi
if [ ! -f node_modules/.package-lock.json ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
    echo "build_web: npm ci (pinned by package-lock.json)" >&2
    npm ci --no-audit --no-fund --ignore-scripts >&2
fi
newest_source=$(find src static build.mjs tsconfig.json package-lock.json -type f -newer dist/main.js 2>/dev/null | head -1 || true)
if [ ! -f dist/main.js ] || [ -n "$newest_source" ]; then
    echo "build_web: type check and bundle" >&2
    npm run --silent build >&2
else
    echo "build_web: dist/ is up to date" >&2
fi
echo "$web/dist"
