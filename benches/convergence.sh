#!/bin/bash
# Time against RMSE for one sample count at a time, each against a converged render of the
# same scene (packet engine; `lancer compare` gives the error).
# usage: benches/convergence.sh SCENE KEY "VALUES" [render flags...]
#   KEY: a [render] key of the scene (spp, gi_samples, light_samples, glossy_samples);
#   env CONVERGED: KEY's value for the converged render (default 1024);
#   env SET: more "key = value" lines for [render], separated by ';'.
set -euo pipefail
scene=$1; key=$2; values=$3; shift 3
bin=${LANCER:-target/release/lancer}
tmp="$(dirname "$scene")/.convergence-$$.toml"   # beside the scene: its mesh paths are relative
dir=$(mktemp -d); trap 'rm -rf "$dir" "$tmp"' EXIT
variant() { # value output [flags] -> render_ms
  local extra; extra=$(printf '%s' "$key = $1;${SET:-}" | tr ';' '\n')
  python3 - "$scene" "$tmp" "$extra" <<'PY'
import sys, re
src, dst, extra = sys.argv[1], sys.argv[2], sys.argv[3]
lines = open(src).read().split('\n')
keys = {l.split('=')[0].strip(): l for l in extra.split('\n') if '=' in l}
out, section = [], None
for l in lines:
    if l.startswith('['):
        section = l.strip()
    k = l.split('=')[0].strip()
    if section == '[render]' and k in keys:
        continue
    out.append(l)
    if l.strip() == '[render]':
        out.extend(keys.values())
open(dst, 'w').write('\n'.join(out))
PY
  "$bin" render "$tmp" -o "$2" --stats "$dir/s.json" "${@:3}" 2>/dev/null
  python3 -c "import json;print(round(json.load(open('$dir/s.json'))['render_ms'], 1))"
}
ms=$(variant "${CONVERGED:-1024}" "$dir/ref.exr" "$@")
echo "converged: $key = ${CONVERGED:-1024} (${SET:-}), $ms ms"
echo "| $key | render_ms | RMSE (linear) | PSNR dB |"
echo "| --- | --- | --- | --- |"
for v in $values; do
  ms=$(variant "$v" "$dir/v.exr" "$@")
  "$bin" compare "$dir/ref.exr" "$dir/v.exr" --json > "$dir/c.json"
  python3 -c "import json;c=json.load(open('$dir/c.json'));print(f\"| $v | $ms | {c['rmse']:.3e} | {c['psnr_db']:.1f} |\")"
done
