#!/bin/sh
# Runs the fuzz target `config_and_steps` (a configuration from bytes, then up to 400
# operations on the controller) for RUNS executions, 1,000,000 by default, and prints
# libFuzzer's final statistics (executions, exec/s, corpus size). The corpus grows in
# fuzz/corpus/config_and_steps/; a crash stops the run and leaves its input under
# fuzz/artifacts/config_and_steps/. No sanitizer: the crate forbids `unsafe`, and debug
# assertions (integer overflow checks) stay on.
#
# Needs a nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
#   fuzz/run.sh            # 10^6 executions
#   fuzz/run.sh 5000000    # more
set -eu
cd "$(dirname "$0")"
RUNS="${1:-1000000}"
exec cargo +nightly fuzz run --sanitizer none config_and_steps -- \
    -runs="$RUNS" -max_len=4096 -print_final_stats=1
