#!/usr/bin/env bash
# A lancer binary for every node of a cluster: compiled for x86-64-v3 (AVX2, FMA, BMI2: Intel
# Haswell and AMD Zen onwards) instead of the build machine's own CPU (.cargo/config.toml's
# target-cpu=native), into target/portable/release/lancer. PERF.md gives what it costs against
# the native build. An older node (no AVX2) needs LANCER_CPU=x86-64-v2 (SSE4.2), slower.
set -euo pipefail
cd "$(dirname "$0")/.."
cpu=${LANCER_CPU:-x86-64-v3}
# RUSTFLAGS replaces .cargo/config.toml's flags, which is what is wanted here.
RUSTFLAGS="-C target-cpu=$cpu" cargo build --release --target-dir target/portable "$@"
echo "built target/portable/release/lancer for $cpu"
