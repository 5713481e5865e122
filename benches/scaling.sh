#!/usr/bin/env bash
# How the cost grows with the mesh: lancer against the Embree peer, side by side in one run,
# on generated UV spheres in the seed room (10 k to 16 M triangles) and on the models of
# ../shared/models placed in the room the same way (scale 0.7 x the sphere's size at
# (1.6, 0.7, 0.6)). For each: load, build, render, wall time, peak resident memory and bytes
# per triangle; a Markdown table on stdout and a log-log SVG plot.
#
# usage: benches/scaling.sh [RUNS] [SIZES] [OUT_DIR]
#   RUNS   renders per case and renderer, the median is kept (default 3; 16 M runs once)
#   SIZES  triangle counts, comma separated (default 10000,100000,1000000,4000000,16000000)
# REPORT_ONLY=1 rewrites the table and the plot from the last run in OUT_DIR.
# Needs target/release/lancer and the peer (../shared/peers/embree/build.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-3}"; SIZES="${2:-10000,100000,1000000,4000000,16000000}"; OUT="${3:-target/scaling}"
LANCER=target/release/lancer; PEERS=../shared/peers/embree; E=target/peers/whitted
[ -x "$LANCER" ] || { echo "build lancer first: cargo build --release" >&2; exit 1; }
[ -x "$E" ] || { echo "build the peer first: $PEERS/build.sh" >&2; exit 1; }
W=8; grep -qw avx512f /proc/cpuinfo && W=16
mkdir -p "$OUT"; cp scenes/seed-room.obj scenes/seed-room.mtl "$OUT/"

# One case: a mesh file placed at scale S and offset T (x,y,z) in the seed room.
run_case() { # name mesh scale tx ty tz runs
  local name=$1 mesh=$2 s=$3 tx=$4 ty=$5 tz=$6 runs=$7
  { grep -v '^#' scenes/seed-room.toml
    printf '\n[[mesh]]\nfile = "%s"\nscale = %s\ntranslate = [%s, %s, %s]\nmaterial = "ball"\n' "$(realpath "$mesh")" "$s" "$tx" "$ty" "$tz"
    printf '\n[material.ball]\nKd = [0.75, 0.75, 0.75]\nKs = [0.0, 0.0, 0.0]\nNs = 1.0\nillum = 1\n'
  } > "$OUT/$name.toml"
  for i in $(seq 1 "$runs"); do
    /usr/bin/time -f '%e %M' -o "$OUT/$name-l$i.time" "$LANCER" render "$OUT/$name.toml" -o "$OUT/$name-l.png" --threads 2 --stats "$OUT/$name-l$i.json" >/dev/null 2>&1
    /usr/bin/time -f '%e %M' -o "$OUT/$name-e$i.time" "$E" --scene target/peers/room.scene --view target/peers/room.view --mode packet --width $W --threads 2 \
      --mesh "$mesh" --mesh-scale "$s" --mesh-translate "$tx,$ty,$tz" --out "$OUT/$name-e.png" >"$OUT/$name-e$i.txt" 2>&1
  done
  echo "$name $runs" >> "$OUT/cases"
}

if [ -z "${REPORT_ONLY:-}" ]; then
rm -f "$OUT/cases"
# The room alone: what every case holds before its mesh (film, batches, the program).
grep -v '^#' scenes/seed-room.toml > "$OUT/room.toml"
for i in $(seq 1 "$RUNS"); do
  /usr/bin/time -f '%e %M' -o "$OUT/room-l$i.time" "$LANCER" render "$OUT/room.toml" -o "$OUT/room-l.png" --threads 2 --stats "$OUT/room-l$i.json" >/dev/null 2>&1
  /usr/bin/time -f '%e %M' -o "$OUT/room-e$i.time" "$E" --scene target/peers/room.scene --view target/peers/room.view --mode packet --width $W --threads 2 --out "$OUT/room-e.png" >"$OUT/room-e$i.txt" 2>&1
done
echo "room $RUNS" >> "$OUT/cases"
IFS=, read -ra sizes <<< "$SIZES"
for n in "${sizes[@]}"; do
  # A UV sphere of 2·lon·(lat − 1) ≈ n triangles with lon = 2·lat.
  lat=$(python3 -c "import math; print(max(3, round(math.sqrt($n / 4))))")
  lon=$((2 * lat))
  mesh="$OUT/sphere-$n.obj"
  [ -s "$mesh" ] || python3 "$PEERS/gen_sphere.py" "$mesh" "$lat" "$lon" >/dev/null
  runs=$RUNS; [ "$n" -ge 16000000 ] && runs=1
  run_case "sphere-$n" "$mesh" 0.7 1.6 0.7 0.6 "$runs"
done
for model in ../shared/models/*.obj; do
  [ -e "$model" ] || continue
  # Centre and size from the vertices: the model fills the sphere's place.
  read -r s tx ty tz < <(python3 - "$model" <<'PY'
import sys
lo, hi = [1e30] * 3, [-1e30] * 3
for line in open(sys.argv[1], errors="replace"):
    if line.startswith("v "):
        p = [float(x) for x in line.split()[1:4]]
        lo = [min(a, b) for a, b in zip(lo, p)]; hi = [max(a, b) for a, b in zip(hi, p)]
s = 1.4 / max(h - l for h, l in zip(hi, lo))
c = [(h + l) / 2 for h, l in zip(hi, lo)]
print(s, 1.6 - s * c[0], 0.7 - s * c[1], 0.6 - s * c[2])
PY
)
  run_case "$(basename "$model" .obj)" "$model" "$s" "$tx" "$ty" "$tz" "$RUNS"
done
fi

if [ -z "${REPORT_ONLY:-}" ]; then
  # Watertight at every size: rays at every vertex and edge midpoint of the same spheres.
  LANCER_WATERTIGHT_SIZES="$SIZES" cargo test --release --test watertight -- --ignored --nocapture 2>/dev/null \
    | grep '^sphere of' > "$OUT/watertight.txt" || true
fi

python3 - "$OUT" "$W" <<'PY'
import json, re, statistics as st, sys, math
out, w = sys.argv[1], sys.argv[2]
def emb(path):
    t = open(path).read()
    g = lambda k: float(re.search(k + r" ([0-9.]+)", t).group(1))
    tri = int(re.search(r"triangles (\d+)", t).group(1))
    return {"load_ms": g("load_ms"), "build_ms": g("build_ms"), "render_ms": g("render_ms"), "triangles": tri}
rows = []
for line in open(f"{out}/cases"):
    name, runs = line.split(); runs = int(runs)
    L, E = [], []
    for i in range(1, runs + 1):
        l = json.load(open(f"{out}/{name}-l{i}.json")); e = emb(f"{out}/{name}-e{i}.txt")
        for d, f in ((l, "l"), (e, "e")):
            wall, kb = open(f"{out}/{name}-{f}{i}.time").read().split()
            d["wall_s"], d["peak_mib"] = float(wall), int(kb) / 1024
        L.append(l); E.append(e)
    m = lambda xs, k: st.median(x[k] for x in xs)
    rows.append((name, L[0]["triangles"], {k: m(L, k) for k in ("load_ms", "build_ms", "render_ms", "wall_s", "peak_mib")},
                 {k: m(E, k) for k in ("load_ms", "build_ms", "render_ms", "wall_s", "peak_mib")}, runs))
print(f"| case | triangles | runs | load ms (lancer / Embree) | build ms | render ms | wall s | peak MiB | bytes per mesh triangle (peak above the room's) |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
room = next((r for r in rows if r[0] == "room"), None)
for name, n, l, e, runs in rows:
    f = lambda k, fmt: f"{fmt.format(l[k])} / {fmt.format(e[k])}"
    if room and name != "room":
        mesh_n = n - room[1]
        bpt = f"{(l['peak_mib'] - room[2]['peak_mib']) * 2**20 / mesh_n:.0f} / {(e['peak_mib'] - room[3]['peak_mib']) * 2**20 / mesh_n:.0f}"
    else:
        bpt = "—"
    print(f"| {name} | {n:,} | {runs} | {f('load_ms', '{:.0f}')} | {f('build_ms', '{:.0f}')} | {f('render_ms', '{:.0f}')} | {f('wall_s', '{:.2f}')} | {f('peak_mib', '{:.0f}')} | {bpt} |")
try:
    lines = open(f"{out}/watertight.txt").read().splitlines()
    print("\nWatertight (rays at every vertex and edge midpoint, 3 origins):")
    for l in lines:
        print(f"- {l}")
except FileNotFoundError:
    pass
# Log-log plot of the spheres: time per phase and peak memory against triangles.
sph = [r for r in rows if r[0].startswith("sphere-")]
if len(sph) >= 2:
    W, H, M, R = 760, 440, 60, 110
    xs = [math.log10(r[1]) for r in sph]
    series = []
    for k, colour in (("load_ms", "#1f77b4"), ("build_ms", "#d62728"), ("render_ms", "#2ca02c"), ("peak_mib", "#9467bd")):
        series.append((k, colour, [math.log10(max(r[2][k], 1e-3)) for r in sph], [math.log10(max(r[3][k], 1e-3)) for r in sph]))
    ys = [y for s in series for y in s[2] + s[3]]
    x0, x1, y0, y1 = min(xs), max(xs), math.floor(min(ys)), math.ceil(max(ys))
    X = lambda x: M + (x - x0) / (x1 - x0 or 1) * (W - M - R)
    Y = lambda y: H - M - (y - y0) / (y1 - y0 or 1) * (H - 2 * M)
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<text x="{W/2}" y="20" text-anchor="middle">Seed room + UV sphere: cost against triangles (log-log); solid lancer, dashed Embree x{w}</text>']
    for d in range(int(y0), int(y1) + 1):
        svg.append(f'<line x1="{M}" x2="{W-R}" y1="{Y(d):.1f}" y2="{Y(d):.1f}" stroke="#eee"/><text x="{M-6}" y="{Y(d)+4:.1f}" text-anchor="end">1e{d}</text>')
    human = lambda n: f"{n / 1e6:.0f} M" if n >= 1e6 else f"{n / 1e3:.0f} k"
    for x, r in zip(xs, sph):
        svg.append(f'<text x="{X(x):.1f}" y="{H-M+16}" text-anchor="middle">{human(r[1])}</text>')
    for i, (k, colour, ly, ey) in enumerate(series):
        for pts, dash in ((ly, ""), (ey, ' stroke-dasharray="5,4"')):
            path = " ".join(f"{X(x):.1f},{Y(y):.1f}" for x, y in zip(xs, pts))
            svg.append(f'<polyline fill="none" stroke="{colour}" stroke-width="2"{dash} points="{path}"/>')
        svg.append(f'<text x="{W-R+8}" y="{M+16*i}" fill="{colour}">{k.replace("_ms", " ms").replace("peak_mib", "peak MiB")}</text>')
    svg.append(f'<text x="{W/2}" y="{H-12}" text-anchor="middle">triangles</text></svg>')
    open(f"{out}/scaling.svg", "w").write("\n".join(svg))
    print(f"\nplot: {out}/scaling.svg")
PY
