#!/bin/bash
# Interleaved A/B timing of two lancer builds (this machine's speed drifts over minutes, so
# the two builds run alternately and the per-pair ratio is the figure to trust).
# usage: benches/ab.sh RUNS BIN_A BIN_B SCENE [render flags...]
set -euo pipefail
runs=$1; a=$2; b=$3; scene=$4; shift 4
dir=$(mktemp -d); trap 'rm -rf "$dir"' EXIT
for i in $(seq "$runs"); do
  "$a" render "$scene" -o "$dir/a.png" --stats "$dir/A$i.json" "$@" 2>/dev/null
  "$b" render "$scene" -o "$dir/b.png" --stats "$dir/B$i.json" "$@" 2>/dev/null
done
python3 - "$runs" "$dir" <<'PY'
import json, statistics as st, sys
n, d = int(sys.argv[1]), sys.argv[2]
ms = {t: [json.load(open(f'{d}/{t}{i}.json'))['render_ms'] for i in range(1, n + 1)] for t in 'AB'}
for t in 'AB':
    r = sorted(ms[t])
    print(t, f"render_ms median {st.median(r):.1f} fastest {r[0]:.1f}; runs", ' '.join(f'{v:.0f}' for v in r))
print(f"median per-pair ratio B/A {st.median(b / a for a, b in zip(ms['A'], ms['B'])):.3f}")
PY
