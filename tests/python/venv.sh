#!/usr/bin/env bash
# Makes (once) the Python virtual environment the recording tests read run.mcap
# with: target/python-venv, from requirements.txt beside this script
# (INCHWORM_PYTHON_VENV and INCHWORM_PYTHON_REQUIREMENTS name another venv and
# file: the DDS peer's, requirements-dds.txt). It is made again only when the
# requirements change (their copy in the venv differs), so CI pays for it once
# per target folder. Prints the venv's python on stdout.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="${INCHWORM_PYTHON_VENV:-$here/../../target/python-venv}"
requirements="${INCHWORM_PYTHON_REQUIREMENTS:-$here/requirements.txt}"
mkdir -p "$(dirname "$venv")"
# One maker at a time: two test binaries may ask at once.
exec 9>"$venv.lock"
flock 9
if ! cmp -s "$requirements" "$venv/requirements.txt" 2>/dev/null; then
  rm -rf "$venv"
  python3 -m venv "$venv" >&2
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r "$requirements" >&2 ||
    { rm -rf "$venv"; echo "venv.sh: pip could not install $requirements" >&2; exit 1; }
  cp "$requirements" "$venv/requirements.txt"
fi
echo "$venv/bin/python"
