#!/usr/bin/env bash
# The exports read by real clients. Today: the .npz export read by NumPy
# (tests/clients/npz_numpy.py), on a small run with an ensemble, two incident directions and
# three channels.
#
#   bash tests/clients/run.sh
#
# Needs python3 with numpy (on Debian: apt-get install python3-numpy). Without it the script
# prints "skipping" and exits 0, or with MICROSURF_REQUIRE_CLIENTS=1 fails (exit 1).
# MICROSURF names the binary (default: target/release/microsurf, built if missing); PYTHON the
# interpreter (default: python3).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
py=${PYTHON:-python3}
if ! "$py" -c 'import numpy' >/dev/null 2>&1; then
  if [[ ${MICROSURF_REQUIRE_CLIENTS:-0} == 1 ]]; then
    echo "FAIL: python3 with numpy is not installed (MICROSURF_REQUIRE_CLIENTS=1)" >&2
    exit 1
  fi
  echo "skipping: python3 with numpy is not installed"
  exit 0
fi
bin=${MICROSURF:-$repo/target/release/microsurf}
if [[ ! -x $bin ]]; then
  (cd "$repo" && cargo build --release)
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat >"$tmp/scene.toml" <<'TOML'
seed = 21
[surface]
alpha = 0.35
points = 4096
correlation_length = 0.1
realizations = 3
[material]
fresnel = "conductor"
preset = "gold"
[beam]
rays = 60000
theta_i_deg = [22.5, 60]
[table]
theta_bins = 18
phi_bins = 36
TOML
"$bin" run "$tmp/scene.toml" --out "$tmp/run" --no-plots --quiet >/dev/null
"$bin" export "$tmp/run" --format npz --out "$tmp/run.npz" >/dev/null
"$py" "$repo/tests/clients/npz_numpy.py" "$tmp/run" "$tmp/run.npz"
