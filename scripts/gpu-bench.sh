#!/usr/bin/env bash
# The program's figures on this machine's GPU in one command: `isolate doctor`, `bench
# render`, `bench perceive`, `bench episode`, `bench dataset` and `python -m isolate.bench`,
# all with --adapter gpu, gathered into one JSON file (format "isolate-gpu-bench/1"), so that
# any machine with a GPU gives the whole table. Nothing in CI depends on it.
#
# usage: scripts/gpu-bench.sh [OUT.json]          (default gpu-bench.json)
#
# Environment:
#   ADAPTER=gpu|software|auto  the adapter every benchmark uses (default gpu; software
#                              gives lavapipe's figures the same way, for comparison)
#   ISOLATE_BIN=PATH           an isolate binary to use (default: cargo build --release)
#   PYTHON=PATH|none           a Python that imports isolate (default: a virtual environment
#                              in target/gpu-bench-venv with the package built --release);
#                              none leaves the Python benchmark out
#   QUICK=1                    the smallest runs (one timed run each, few frames and
#                              samples): checks the script, not the machine
# Exit status: 0 with OUT written; 2 when a benchmark fails or the adapter is missing
# (nothing written).
set -euo pipefail
cd "$(dirname "$0")/.."

out="${1:-gpu-bench.json}"
adapter="${ADAPTER:-gpu}"
case "$adapter" in
  gpu|software|auto) ;;
  *) echo "gpu-bench.sh: ADAPTER=$adapter: expected gpu, software or auto" >&2; exit 2 ;;
esac
if [ ! -d "$(dirname -- "$out")" ]; then
  echo "gpu-bench.sh: $(dirname -- "$out") is not a folder" >&2
  exit 2
fi

if [ -n "${ISOLATE_BIN:-}" ]; then
  bin="$ISOLATE_BIN"
else
  echo "== cargo build --release" >&2
  cargo build --release --quiet
  bin=target/release/isolate
fi
[ -x "$bin" ] || { echo "gpu-bench.sh: $bin is not an executable" >&2; exit 2; }

if [ "${QUICK:-0}" = 1 ]; then
  runs=(--runs 1); frames=(--frames 5); samples=(--samples 1 --planner paper); steps=(--steps 4 --runs 1 --size 64)
else
  runs=(); frames=(); samples=(); steps=()
fi

work="$(mktemp -d)"
trap 'rm -rf "$work" "$out.tmp.$$"' EXIT

# Fails the script, naming the step, with what it printed.
step() {
  local name="$1"; shift
  echo "== $name" >&2
  if ! "$@" >"$work/$name.json" 2>"$work/$name.err"; then
    echo "gpu-bench.sh: $name failed:" >&2
    cat "$work/$name.err" >&2
    exit 2
  fi
}

step doctor "$bin" doctor --json --adapter "$adapter"
step render "$bin" bench --json --adapter "$adapter" "${runs[@]}" render "${frames[@]}"
step perceive "$bin" bench --json --adapter "$adapter" "${runs[@]}" perceive "${frames[@]}"
step episode "$bin" bench --json --adapter "$adapter" "${runs[@]}" episode
step dataset "$bin" bench --json --adapter "$adapter" dataset "${samples[@]}"

python="${PYTHON:-}"
if [ -z "$python" ]; then
  venv=target/gpu-bench-venv
  if ! "$venv/bin/python" -c "import isolate" >/dev/null 2>&1; then
    echo "== building the Python package (release) into $venv" >&2
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q maturin numpy gymnasium
  fi
  (cd python && VIRTUAL_ENV="$PWD/../$venv" "../$venv/bin/maturin" develop --release --quiet) >&2
  python="$venv/bin/python"
fi
if [ "$python" != none ]; then
  step python "$python" -m isolate.bench --json --adapter "$adapter" "${steps[@]}"
fi

# One object: the machine, then each benchmark's own JSON under its name.
python3 - "$work" "$out.tmp.$$" "$adapter" <<'EOF'
import json, os, platform, sys
work, out, adapter = sys.argv[1:4]
names = ["doctor", "render", "perceive", "episode", "dataset", "python"]
report = {
    "format": "isolate-gpu-bench/1",
    "adapter_asked": adapter,
    "machine": {"system": platform.platform(), "cpus": os.cpu_count()},
}
for name in names:
    path = os.path.join(work, name + ".json")
    if os.path.exists(path):
        with open(path) as f:
            report[name] = json.load(f)
with open(out, "w") as f:
    json.dump(report, f, indent=2)
    f.write("\n")
EOF
mv "$out.tmp.$$" "$out"
echo "wrote $out" >&2
