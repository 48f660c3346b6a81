#!/usr/bin/env bash
# The edit loop of a model in a crate of a user's own: how long a rebuild takes
# after a one-coefficient edit, and how fast the solver it builds runs, for each build profile.
#
#   benches/edit_loop.sh [EDITS] [PROFILE...]     (defaults: 4 edits; profiles release and edit)
#
# Assembles a crate in a temporary folder: benches/edit_loop/src/main.rs, models/bluerov2.rs as
# its model.rs, `oc` by path, this repository's Cargo.lock (through examples/own_model) and
# .cargo/config.toml (the target CPU), and the profiles of the workspace's Cargo.toml. For each
# profile: one build, then EDITS rebuilds, each after toggling the moment of inertia IZ of
# model.rs between 0.16 and 0.17, timed. Then the programs of all profiles, in turn, five rounds
# (side by side, as this machine's speed drifts within minutes; compare the lowest medians).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
edits=${1:-4}
shift || true
if [ $# -gt 0 ]; then profiles=("$@"); else profiles=(release edit); fi
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
mkdir -p "$dir/src" "$dir/.cargo"
cp "$repo/benches/edit_loop/src/main.rs" "$dir/src/main.rs"
cp "$repo/models/bluerov2.rs" "$dir/src/model.rs"
cp "$repo/examples/own_model/Cargo.lock" "$dir/Cargo.lock"
cp "$repo/.cargo/config.toml" "$dir/.cargo/config.toml"
{
  printf '[package]\nname = "edit_loop"\nversion = "0.1.0"\nedition = "2021"\npublish = false\n\n'
  printf '[dependencies]\noc = { path = "%s/oc" }\n\n[workspace]\n\n' "$repo"
  # The workspace's profiles, verbatim.
  awk '/^\[/ {p = /^\[profile\./} p' "$repo/Cargo.toml"
} >"$dir/Cargo.toml"
cd "$dir"
grep -q 'pub const IZ: f64 = 0.16;' src/model.rs || { echo "models/bluerov2.rs: IZ is not 0.16" >&2; exit 1; }
for profile in "${profiles[@]}"; do
  echo "== profile $profile: first build (all dependencies) …"
  cargo build --offline --quiet --profile "$profile"
  times=()
  value=0.16
  for _ in $(seq "$edits"); do
    value=$([ "$value" = 0.16 ] && echo 0.17 || echo 0.16)
    sed -i "s/pub const IZ: f64 = [0-9.]*;/pub const IZ: f64 = $value;/" src/model.rs
    start=$EPOCHREALTIME
    cargo build --offline --quiet --profile "$profile"
    times+=("$(awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.2f", b - a }')")
  done
  echo "rebuild after an edit (s): ${times[*]}"
done
for round in 1 2 3 4 5; do
  for profile in "${profiles[@]}"; do
    echo "round $round, $profile: $("target/$profile/edit_loop")"
  done
done
