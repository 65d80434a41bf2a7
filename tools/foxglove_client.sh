#!/usr/bin/env bash
# Install Foxglove's own WebSocket client library for the live view's test, from the lockfile
# (test/foxglove_client/package-lock.json), with npm ci. Idempotent: does nothing when the lock
# is unchanged. Without npm it says so and does nothing (the test then skips, except in CI,
# where TRMS_REQUIRE_NODE=1 makes it fail).
set -euo pipefail
root="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
dir="$root/test/foxglove_client"
if ! command -v npm >/dev/null 2>&1; then
  echo "foxglove_client: npm not found; the live view's Foxglove-client test will skip" >&2
  exit 0
fi
want=$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)
stamp="$dir/node_modules/.trms-stamp"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
echo "foxglove_client: installing @foxglove/ws-protocol (npm ci)" >&2
log="$(mktemp)"
if ! (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error) >"$log" 2>&1; then
  tail -n 20 "$log" >&2
  echo "foxglove_client: error: npm ci failed" >&2
  rm -f "$log"
  exit 1
fi
rm -f "$log"
echo "$want" >"$stamp"
