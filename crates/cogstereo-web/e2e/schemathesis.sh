#!/usr/bin/env bash
# Schemathesis against the served OpenAPI document: no request it makes may get a 5xx. It sends
# the server's token as a script does, read from --token-file (which must be mode 0600).
# schemathesis.sh BINARY PAIR_DIR VENV
set -euo pipefail
bin=$1 pair=$2 venv=$3
[ -x "$venv/bin/schemathesis" ] || { python3 -m venv "$venv" && "$venv/bin/pip" install -q "schemathesis==4.32.5"; }
work=$(mktemp -d)
"$bin" serve --kb "$work/kb.db" "$pair" --addr 127.0.0.1:0 --token-file "$work/token" 2> "$work/stderr" &
server=$!
# SIGTERM: a background job of a script ignores SIGINT.
trap 'kill $server 2>/dev/null || true; wait $server 2>/dev/null || true; rm -rf "$work"' EXIT
url=""
for _ in $(seq 100); do
  # A whole first line only.
  [ "$(wc -l < "$work/stderr")" -ge 1 ] && url=$(sed -n '1s/^listening on //p' "$work/stderr")
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || { echo "the server did not start: $(cat "$work/stderr")" >&2; exit 1; }
# The token file is written before the first line.
mode=$(stat -c %a "$work/token")
[ "$mode" = 600 ] || { echo "--token-file is mode $mode, not 600" >&2; exit 1; }
token=$(cat "$work/token")
"$venv/bin/schemathesis" run "$url/api/openapi.json" --checks not_a_server_error --max-examples 25 --no-color \
  -H "X-Cogstereo-Token: $token"
