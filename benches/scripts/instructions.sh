#!/usr/bin/env bash
# Instructions per lookup of cases of the lookup bench, under callgrind: they
# repeat exactly from run to run, where times on a shared machine do not.
#
#   benches/scripts/instructions.sh 'l1_hit_batch_of_256/box$' 'l1_hit_batch_of_256/gaussian$'
#
# Counts the instructions inside `batch::run` and divides by its calls times
# the lookups per call (256 in every case of the bench); then again without
# the one-off work of making tiles' row integrals and decoded texels (inside
# `BatchTiles::integrate` and `TileCache::decode`), whose share depends on
# how many batches callgrind ran; and in steady state: the difference from a
# second, longer run, over the difference in batches, so that the batches
# before a tile is decoded (point, bilinear and trilinear read its bytes until
# then, about the first eighth of the short run) drop out too. Needs valgrind.
# BIN=path counts a bench binary built before (to set builds side by side).
set -euo pipefail
command -v valgrind >/dev/null || { echo "needs valgrind (apt-get install valgrind)" >&2; exit 1; }
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${BIN:-}; [ -n "$bin" ] || bin=$(cd "$root" && cargo bench -p vtex-client --bench lookup --no-run 2>&1 |
    sed -n 's/.*Executable .*(\(.*\))$/\1/p' | tail -1)
[[ $bin = /* ]] || bin="$root/$bin"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# Runs callgrind on `$1` for `$2` seconds of the bench's profile mode; prints
# the instructions inside batch::run, its calls, and the one-off tables' share.
count() {
    (cd "$work" && valgrind --tool=callgrind --callgrind-out-file=out \
        --toggle-collect='vtex_client::batch::run' \
        "$bin" --bench --profile-time "$2" "$1" >/dev/null 2>&1)
    total=$(sed -n 's/^summary: \([0-9]*\).*/\1/p' "$work/out")
    # Calls of batch::run: the `calls=` line after each call site naming it
    # (callgrind names a function once, by number after).
    id=$(grep -o '^c\?fn=([0-9]*) vtex_client::batch::run$' "$work/out" | head -1 | grep -o '([0-9]*)' || true)
    calls=$(awk -v site="cfn=$id" '$1 == site || index($0, site " ") == 1 { getline; split($1, c, "="); n += c[2] } END { print n + 0 }' "$work/out")
    # Inclusive costs of the one-off tables (callgrind_annotate's lines "N (P%)  file:function [binary]").
    tables=$(callgrind_annotate --inclusive=yes "$work/out" 2>/dev/null |
        { grep -E 'BatchTiles::integrate \[|TileCache::decode \[' || true; } |
        awk '{ gsub(",", "", $1); n += $1 } END { print n + 0 }')
    echo "$total $calls $tables"
}
for case in "$@"; do
    read -r total calls tables < <(count "$case" 1)
    if [[ $calls -eq 0 ]]; then
        echo "$case: no calls of batch::run found" >&2
        continue
    fi
    read -r more more_calls _ < <(count "$case" 4)
    awk -v c="$case" -v t="$total" -v n="$calls" -v m="$tables" -v t2="$more" -v n2="$more_calls" 'BEGIN {
        steady = n2 > n ? sprintf("%.1f", (t2 - t) / ((n2 - n) * 256)) : "?"
        printf "%s: %.0f instructions per lookup, %.0f without making tables (%d batches), %s in steady state (%d batches more)\n", c, t / (n * 256), (t - m) / (n * 256), n, steady, n2 - n }'
done
