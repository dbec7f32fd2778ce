# Sourced by scripts/test and scripts/reproduce: creates (or reuses) the Python virtual
# environment with the pinned packages of tests/python/requirements.txt and sets $PY to its python.
# The venv lives in target/venv (override with LIPJAW_VENV); it is rebuilt when the requirements
# change (a hash of the file is kept beside it). Needs only python3 with the venv module and pip.
_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_venv="${LIPJAW_VENV:-$_root/target/venv}"
_req="$_root/tests/python/requirements.txt"
_stamp="$_venv/.lipjaw-requirements.sha256"
if [ ! -x "$_venv/bin/python" ]; then
    echo "== creating the Python venv in $_venv"
    python3 -m venv "$_venv" || { echo "error: python3 -m venv failed (install python3-venv)" >&2; return 1; }
fi
if ! { [ -f "$_stamp" ] && sha256sum --status -c "$_stamp"; } 2>/dev/null; then
    echo "== installing pinned Python packages ($_req)"
    "$_venv/bin/python" -m pip install --disable-pip-version-check -q -r "$_req" || return 1
    sha256sum "$_req" > "$_stamp"
fi
PY="$_venv/bin/python"
export PY
