# Sourced by scripts/test and scripts/reproduce: sets TARGET_DIR to cargo's target directory
# (CARGO_TARGET_DIR or build.target-dir may move it away from ./target), so that the CLI the
# Python side runs is the one cargo just built, not a stale one left in ./target.
TARGET_DIR=$(cargo metadata --format-version 1 --no-deps 2>/dev/null \
    | python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])' 2>/dev/null) \
    || TARGET_DIR="$PWD/target"
