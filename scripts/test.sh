#!/usr/bin/env bash
# The whole test suite, the same locally and in CI (like rapier's run-ci-checks.sh):
# install what is missing (the software Vulkan driver, rustfmt, clippy, pycocotools), then
# cargo fmt --check, cargo clippy -D warnings (the crate and the Python package, one
# workspace), cargo doc -D warnings, and the tests; then the Python package (python/):
# built into a virtual environment with maturin, and its tests (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."

# What the builds below may fill: said at the start and before each large build, so that a
# run that stops on a full disk shows how much there was.
disk_free() {
  echo "== disk: $(df -h --output=avail . | tail -n 1 | tr -d ' ') free here, target/ holds $(du -sh target 2>/dev/null | cut -f1)"
}
disk_free

SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi

have_vulkan_icd() {
  compgen -G "/usr/share/vulkan/icd.d/*.json" >/dev/null || compgen -G "/etc/vulkan/icd.d/*.json" >/dev/null
}
have_vulkan_loader() {
  ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null
}
if ! have_vulkan_icd || ! have_vulkan_loader; then
  echo "== installing the software Vulkan driver (Mesa lavapipe)"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends \
    mesa-vulkan-drivers libvulkan1
fi
for component in rustfmt clippy; do
  if ! cargo "${component/rustfmt/fmt}" --version >/dev/null 2>&1; then
    rustup component add "$component"
  fi
done

# pycocotools and webdataset, for the tests that load the dataset with the COCO API and
# read its WebDataset export; kubernetes-validate (and PyYAML), for the offline check of the
# Kubernetes manifests against the API schemas; pybullet, which loads the robot's URDF and
# checks its forward kinematics against ours; websocket-client, which drives headless
# Chromium (Debian's chromium, installed below) over the DevTools protocol to test
# report.html; rerun-sdk, which reads the rerun recordings back.
if [ -z "${ISOLATE_PYTHON:-}" ]; then
  venv=target/coco-venv
  if ! "$venv/bin/python" -c "import pycocotools, webdataset, kubernetes_validate, yaml, pybullet, websocket, rerun" >/dev/null 2>&1; then
    echo "== installing pycocotools, webdataset, kubernetes-validate, pybullet, websocket-client and rerun-sdk into $venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q pycocotools webdataset kubernetes-validate pyyaml pybullet websocket-client 'rerun-sdk==0.36.*'
  fi
  export ISOLATE_PYTHON="$PWD/$venv/bin/python"
fi
export ISOLATE_PYCOCOTOOLS="${ISOLATE_PYCOCOTOOLS:-require}"
export ISOLATE_WEBDATASET="${ISOLATE_WEBDATASET:-require}"
export ISOLATE_KUBERNETES_VALIDATE="${ISOLATE_KUBERNETES_VALIDATE:-require}"
export ISOLATE_PYBULLET="${ISOLATE_PYBULLET:-require}"
export ISOLATE_RERUN="${ISOLATE_RERUN:-require}"

# Headless Chromium for the report.html test (the page loaded as a user's browser loads it).
if ! command -v chromium >/dev/null 2>&1 && [ "${ISOLATE_CHROMIUM:-require}" != skip ]; then
  echo "== installing chromium"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends chromium
fi
export ISOLATE_CHROMIUM="${ISOLATE_CHROMIUM:-require}"

# A single-node SLURM cluster for the job-array test (Debian's slurm-wlm), stopped on exit;
# ISOLATE_SLURM_TESTS=require makes that test fail, not skip, when the cluster is not up.
if ! command -v sbatch >/dev/null 2>&1 && [ "${ISOLATE_SLURM_TESTS:-require}" != skip ]; then
  echo "== installing slurm-wlm"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends slurm-wlm
fi
export ISOLATE_SLURM_TESTS="${ISOLATE_SLURM_TESTS:-require}"
if [ "$ISOLATE_SLURM_TESTS" != skip ]; then
  slurm_dir="$(mktemp -d)"
  trap 'scripts/slurm-cluster.sh stop "$slurm_dir"' EXIT
  if scripts/slurm-cluster.sh start "$slurm_dir"; then
    export SLURM_CONF="$slurm_dir/slurm.conf"
  else
    echo "== the SLURM cluster did not start (see above): the SLURM test will fail"
  fi
fi

# The three-host SLURM test (network namespaces, tests/slurm_hosts.rs) must run where
# namespaces can be made (root, `ip netns`); elsewhere it is skipped, saying so.
if [ -z "${ISOLATE_NETNS_TESTS:-}" ]; then
  probe="isolate-probe-$$"
  # A namespace holding a bridge and a veth pair: what the test cluster is made of.
  if ip netns add "$probe" 2>/dev/null &&
    ip -n "$probe" link add br0 type bridge 2>/dev/null &&
    ip -n "$probe" link add veth0 type veth peer name veth1 2>/dev/null &&
    command -v nsenter >/dev/null && command -v unshare >/dev/null; then
    ip netns del "$probe"
    export ISOLATE_NETNS_TESTS=require
  else
    ip netns del "$probe" 2>/dev/null || true
    echo "== no network namespaces (with bridges and veth pairs) here: the three-host SLURM test is skipped"
    export ISOLATE_NETNS_TESTS=skip
  fi
fi

# GPU tests must find an adapter (lavapipe at least); set skip to run without one.
export ISOLATE_GPU_TESTS="${ISOLATE_GPU_TESTS:-require}"
# The Vulkan loader complains on stderr when this is unset; give it a private folder.
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
  XDG_RUNTIME_DIR="$(mktemp -d)"
  export XDG_RUNTIME_DIR
fi

# The workspace is the crate and the Python package (python/): one lock, one target folder.
# Its members are checked together, so that the dependencies' features are the same in
# every build below and each dependency is built once.
FEATURES="isolate/rerun,isolate-python/rerun"
echo "== cargo fmt --all --check"
cargo fmt --all --check
# The default build (no rerun) and the build with rerun recordings (`--features rerun`,
# which the tests use) are both linted; the tests run with the feature.
echo "== cargo clippy --workspace --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo clippy --workspace --all-targets --features $FEATURES -- -D warnings"
cargo clippy --workspace --all-targets --features "$FEATURES" -- -D warnings
echo "== cargo doc --no-deps (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps -q
disk_free
echo "== cargo test --workspace --features $FEATURES"
cargo test --workspace --features "$FEATURES"
disk_free

# The default build's refusals of recordings (tests/feature_off.rs, empty with the feature)
# need a test build without it, in which about sixty dependencies resolve with other
# features and are built again (3 min 30 s from a fresh clone here, docs/ci.md): run when
# ISOLATE_FEATURE_OFF_TESTS=require, as CI's time cannot spare it; said when skipped.
case "${ISOLATE_FEATURE_OFF_TESTS:-skip}" in
  require)
    echo "== cargo test -p isolate --test feature_off (no features)"
    cargo test -p isolate --test feature_off
    ;;
  skip)
    echo "== skipped: the feature-off tests (cargo test -p isolate --test feature_off; set ISOLATE_FEATURE_OFF_TESTS=require to run them)"
    ;;
  *)
    echo "ISOLATE_FEATURE_OFF_TESTS=${ISOLATE_FEATURE_OFF_TESTS} is neither require nor skip" >&2
    exit 2
    ;;
esac

# The Python package, its Rust side linted above with the workspace: built into its own
# virtual environment (maturin develop: the dev profile, the dependencies the tests built
# above reused, with rerun recordings), and its tests.
pyvenv="$PWD/target/py-venv"
if ! "$pyvenv/bin/python" -c "import maturin, gymnasium, numpy, pytest" >/dev/null 2>&1; then
  echo "== installing maturin, gymnasium, numpy and pytest into target/py-venv"
  python3 -m venv "$pyvenv"
  "$pyvenv/bin/pip" install -q maturin gymnasium numpy pytest
fi
echo "== python/: maturin develop --features rerun"
(cd python && VIRTUAL_ENV="$pyvenv" "$pyvenv/bin/maturin" develop --features rerun)
disk_free
echo "== python/: pytest"
ISOLATE_BIN="$PWD/target/debug/isolate" "$pyvenv/bin/python" -m pytest -q python/tests
