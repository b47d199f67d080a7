#!/usr/bin/env bash
# Times lookup-bench binaries of two (or more) builds side by side: ROUNDS
# rounds, each running every binary in turn on one core, then per case and
# binary the tenth percentile of criterion's samples (ns per lookup), each
# round's and their median. On a shared machine other work only ever adds
# time, so the fast end of the samples moves less from run to run than their
# median; the median of the medians is printed too.
#
#   benches/scripts/alternate.sh 3 'l1_hit_batch_of_256/gaussian' old=/tmp/lookup-old new=target/release/deps/lookup-…
#
# LABEL=BIN names a binary (built before, e.g. with `cargo bench -p
# vtex-client --bench lookup --no-run`, and copied aside). Every case of the
# lookup bench runs batches of 256 lookups. Needs python3 and taskset.
set -euo pipefail
[ $# -ge 3 ] || { sed -n '2,13p' "$0" >&2; exit 2; }
rounds=$1 filter=$2
shift 2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for round in $(seq "$rounds"); do
    for spec in "$@"; do
        label=${spec%%=*} bin=${spec#*=}
        [[ $bin = /* ]] || bin="$PWD/$bin"
        rm -rf "$work/target"
        (cd "$work" && taskset -c 1 "$bin" --bench --warm-up-time 1 --measurement-time 3 "$filter") \
            >/dev/null 2>"$work/err" || { cat "$work/err" >&2; exit 1; }
        for sample in "$work"/target/criterion/*/*/new/sample.json; do
            case=$(basename "$(dirname "$(dirname "$sample")")")
            python3 - "$sample" "$label" "$case" >>"$work/rounds" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
ns = sorted(t / i / 256 for t, i in zip(d["times"], d["iters"]))
print(sys.argv[2], sys.argv[3], ns[len(ns) // 10], ns[len(ns) // 2])
PY
        done
    done
done
python3 - "$work/rounds" <<'PY'
import collections, statistics, sys
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    label, case, p10, median = line.split()
    runs[(case, label)].append((float(p10), float(median)))
print("| case | build | p10 per round | median of p10 | median of medians |")
print("|---|---|---|---:|---:|")
for (case, label), v in sorted(runs.items()):
    p10s = ", ".join(f"{p:.1f}" for p, _ in v)
    print(f"| {case} | {label} | {p10s} | {statistics.median(p for p, _ in v):.1f} "
          f"| {statistics.median(m for _, m in v):.1f} |")
PY
