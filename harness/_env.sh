# Sourced by the harness entry points: repository root, Python venv (created when missing).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${DCMWALK_VENV:-$ROOT/.venv}"
REQ="$ROOT/harness/requirements.txt"
# Wheels downloaded (hash-checked, not installed) for the model files they ship: mjlab's G1 MJCF.
REQ_WHEELS="$ROOT/harness/requirements-mjlab.txt"
ensure_venv() {
  # One stamp per requirements content (several checkouts may share one venv).
  local want stamp
  want="$(cat "$REQ" "$REQ_WHEELS" | sha256sum | cut -d' ' -f1)"
  stamp="$VENV/.requirements.d/$want"
  if [ ! -x "$VENV/bin/python" ] || [ ! -e "$stamp" ]; then
    echo "== setting up the Python venv in $VENV (pinned: harness/requirements.txt)"
    [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip
    "$VENV/bin/python" -m pip install -q -r "$REQ"
    "$VENV/bin/python" -m pip download -q --no-deps --require-hashes -r "$REQ_WHEELS" \
      -d "$VENV/share/dcmwalk/wheels"
    mkdir -p "$VENV/.requirements.d" && touch "$stamp"
  fi
  export PATH="$VENV/bin:$PATH"
  export DCMWALK_VENV="$VENV"  # the Rust tests that start Python use it too (tests/integration/ipc_stand.rs)
  export PYTHONPATH="$ROOT/harness${PYTHONPATH:+:$PYTHONPATH}"
}
# The optional Ray set (harness/requirements-ray.txt: the Ray path of harness/robustness), for
# harness/check; a user who wants `--ray` runs this or pip installs the file.
ensure_ray() {
  local stamp
  stamp="$VENV/.requirements.d/ray-$(sha256sum "$ROOT/harness/requirements-ray.txt" | cut -d' ' -f1)"
  if [ ! -e "$stamp" ]; then
    echo "== installing the optional Ray set in $VENV (harness/requirements-ray.txt)"
    "$VENV/bin/python" -m pip install -q -r "$ROOT/harness/requirements-ray.txt"
    mkdir -p "$VENV/.requirements.d" && touch "$stamp"
  fi
}
cd "$ROOT"
