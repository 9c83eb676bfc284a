#!/usr/bin/env bash
# The README's test command: everything a fresh machine needs, then the whole test suite.
# The repository carries what the tests read (drill meshes, the paper's tables, the model);
# setup.sh fetches the one thing it cannot carry, ONNX Runtime's library.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# The multi-process tests start the stage binaries from target/debug: build them first, so a
# test never runs cargo itself and never finds a stale binary.
cargo build --workspace --bins --locked
cargo test --workspace --locked "$@"
