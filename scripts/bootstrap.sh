#!/usr/bin/env bash
# Set up granfail on a fresh machine: a virtual environment in .venv with granfail installed.
#   scripts/bootstrap.sh          the package and its dependencies (enough for the main job)
#   scripts/bootstrap.sh --test   also the test dependencies, and the Debian package `liggghts`
#                                 for the LIGGGHTS cross-checks (needs root or sudo for apt-get)
set -euo pipefail
cd "$(dirname "$0")/.."
extras=""
if [[ "${1:-}" == "--test" ]]; then
    extras="[test,dask]"
    if ! command -v liggghts >/dev/null 2>&1; then
        sudo_cmd=""
        [[ $(id -u) -ne 0 ]] && sudo_cmd="sudo"
        echo "bootstrap: installing the Debian package liggghts" >&2
        $sudo_cmd apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq liggghts >/dev/null
    fi
fi
python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { echo "granfail needs Python 3.11+" >&2; exit 1; }
[[ -x .venv/bin/python ]] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".${extras}"
echo "bootstrap: ready (.venv)" >&2
