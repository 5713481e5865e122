#!/bin/bash
# How evenly `--part I/N` splits a render: for each N, every part rendered on one thread
# (3 runs, median render_ms) with its ray count, against N horizontal bands of the same image
# (`--crop`, the split a naive farm would make). Prints, per N, the largest part over the mean
# (1 is perfect balance) for rays and for time, and the overhead of N processes: the sum of the
# parts' total_ms (load and build repeated per part) over one render's.
# usage: benches/parts.sh SCENE "N..." [render flags...]
set -euo pipefail
scene=$1; counts=$2; shift 2
bin=${LANCER:-target/release/lancer}
dir=$(mktemp -d); trap 'rm -rf "$dir"' EXIT
run() { # name, flags...: median of 3 one-thread runs, keeps the last stats
  local name=$1; shift
  for r in 1 2 3; do "$bin" render "$scene" --threads 1 --stats "$dir/$name.$r.json" "$@" 2>/dev/null; done
}
size=$("$bin" render "$scene" -o "$dir/probe.png" --stats "$dir/probe.json" "$@" 2>/dev/null; python3 -c "import json;d=json.load(open('$dir/probe.json'));print(d['width'],d['height'])")
read -r width height <<<"$size"
run full -o "$dir/full.png" "$@"
for n in $counts; do
  for i in $(seq 0 $((n - 1))); do
    run "part-$n-$i" -o "$dir/p.exr" --part "$i/$n" "$@"
    y0=$((height * i / n)); y1=$((height * (i + 1) / n))
    run "band-$n-$i" -o "$dir/b.png" --crop "0,$y0,$width,$((y1 - y0))" "$@"
  done
done
python3 - "$dir" "$counts" <<'PY'
import json, statistics as st, sys
d, counts = sys.argv[1], [int(c) for c in sys.argv[2].split()]
def load(name):
    runs = [json.load(open(f'{d}/{name}.{r}.json')) for r in (1, 2, 3)]
    return {k: st.median(r[k] for r in runs) for k in ('render_ms', 'total_ms', 'rays_total')}
full = load('full')
print(f"one render: render {full['render_ms']:.1f} ms, total {full['total_ms']:.1f} ms, {full['rays_total']:.0f} rays")
print("| N | parts: max/mean rays | max/mean render_ms | bands: max/mean rays | max/mean render_ms | sum of parts' total_ms / one render's |")
print("| --- | --- | --- | --- | --- | --- |")
for n in counts:
    row = []
    for kind in ('part', 'band'):
        runs = [load(f'{kind}-{n}-{i}') for i in range(n)]
        for k in ('rays_total', 'render_ms'):
            v = [r[k] for r in runs]
            row.append(f"{max(v) / st.mean(v):.2f}")
        if kind == 'part':
            overhead = sum(r['total_ms'] for r in runs) / full['total_ms']
    print(f"| {n} | {' | '.join(row)} | {overhead:.2f} |")
PY
