#!/usr/bin/env bash
# The Python side of the test command: a fresh virtual environment, the package installed
# from the checkout with pip (maturin builds the extension, reusing the workspace's target/),
# then pytest over the package's tests and the repository's Python checks.
#
# Run from anywhere: bash tests/python.sh. Needs python3 (3.9 or later) with venv and pip,
# and the registry for numpy, gymnasium, pytest, mcap, mcap-protobuf-support, jsonschema and
# websockets (the decoders of the view channels and a Foxglove WebSocket client), and
# mo-gymnasium (the multi-objective environments are tested through its LinearReward) and
# scikit-learn (lcsbot.sklearn's XCSClassifier and its estimator checks).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv="$root/target/py-venv"
python="${PYTHON:-python3}"

echo "== python: fresh venv at $venv"
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet pytest mcap mcap-protobuf-support jsonschema websockets mo-gymnasium scikit-learn

echo "== python: pip install ./common/python"
CARGO_TARGET_DIR="$root/target" "$venv/bin/pip" install --quiet "$root/common/python"

echo "== python: pytest"
tests=(common/python/tests)
if [ -d tests/python ]; then tests+=(tests/python); fi
LCSBOT_BIN="${LCSBOT_BIN:-$root/target/release/lcsbot}" "$venv/bin/python" -m pytest -q "${tests[@]}"
