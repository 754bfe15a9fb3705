#!/usr/bin/env bash
# Builds the firmware example (crates/fxtc-fw) for the Cortex-M4F in f32 and in f64, runs both
# under QEMU's mps2-an386 machine with -icount shift=0 (one nanosecond of virtual time per
# instruction), and checks:
#   * both runs reach the end of the 20-s Example A loop (20001 steps per mode);
#   * the final |z1| of the f32 firmware agrees with the host f32 run (the example
#     `single_precision --final`, built without `std` so both use the `libm` crate; the dev
#     profile gives the same bits as release, and CI's no_std build step has built its
#     dependencies) to a relative 1e-6 (measured: equal in every printed digit);
#   * f32 at most 3000 instructions per step and at least 5x fewer than f64;
#   * flash (.vector_table + .text + .rodata) at most 64 KiB, RAM (.data + .bss + peak stack)
#     at most 8 KiB, for both builds.
# Prints "skipped: <why>" and exits 0 when the target or QEMU is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
TARGET=thumbv7em-none-eabihf
REL_TOL=1e-6
QEMU=${QEMU:-qemu-system-arm}

if ! command -v "$QEMU" >/dev/null 2>&1; then
    echo "skipped: $QEMU is not installed (Debian package qemu-system-arm)"
    exit 0
fi
if ! rustc --print sysroot >/dev/null 2>&1 \
    || [ ! -d "$(rustc --print sysroot)/lib/rustlib/$TARGET" ]; then
    echo "skipped: the Rust target $TARGET is not installed (rustup target add $TARGET)"
    exit 0
fi

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
elf=crates/fxtc-fw/target/$TARGET/release/fxtc-fw
for prec in f32 f64; do
    features=()
    [ "$prec" = f64 ] && features=(--features f64)
    (cd crates/fxtc-fw && cargo build --release --quiet "${features[@]}")
    cp "$elf" "$out/fxtc-fw-$prec.elf"
    timeout 300 "$QEMU" -machine mps2-an386 -cpu cortex-m4 -nographic -icount shift=0 \
        -semihosting-config enable=on,target=native -kernel "$out/fxtc-fw-$prec.elf" \
        | tee "$out/$prec.txt"
done
cargo run --quiet -p fxtc-core --no-default-features --example single_precision \
    -- --final >"$out/host.txt"

python3 - "$out" "$REL_TOL" <<'PY'
import re
import shutil
import subprocess
import sys
from pathlib import Path

out, rel_tol = Path(sys.argv[1]), float(sys.argv[2])
host = dict(line.split() for line in (out / "host.txt").read_text().splitlines())
failures = []


def check(ok: bool, what: str) -> None:
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


def sections(elf: Path) -> dict[str, int]:
    tool = shutil.which("size") or shutil.which("llvm-size") or "size"
    text = subprocess.run([tool, "-A", str(elf)], capture_output=True, text=True, check=True)
    sizes = {}
    for line in text.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


ips = {}
for prec in ("f32", "f64"):
    text = (out / f"{prec}.txt").read_text()
    check("done" in text.splitlines(), f"{prec}: the firmware ran to the end")
    for mode in ("paper", "compensated"):
        m = re.search(rf"^mode {mode} steps (\d+) final_abs_z1 (\S+)", text, re.M)
        n = re.search(rf"^mode {mode} step_ticks \d+ instructions_per_step (\S+)", text, re.M)
        if m is None or n is None:
            check(False, f"{prec} {mode}: no result line")
            continue
        check(int(m.group(1)) == 20001, f"{prec} {mode}: {m.group(1)} steps (20001 expected)")
        ips[prec, mode] = float(n.group(1))
        if prec == "f32":
            fw, ref = float(m.group(2)), float(host[mode])
            err = abs(fw - ref) / abs(ref)
            check(err <= rel_tol, f"f32 {mode}: final |z1| {fw:.12f} target, {ref:.12f} host "
                  f"(relative difference {err:.1e}, tolerance {rel_tol:.0e})")
    peak = re.search(r"^stack_peak_bytes (\d+)", text, re.M)
    s = sections(out / f"fxtc-fw-{prec}.elf")
    flash = s.get(".vector_table", 0) + s.get(".text", 0) + s.get(".rodata", 0)
    ram = s.get(".data", 0) + s.get(".bss", 0) + (int(peak.group(1)) if peak else 1 << 30)
    check(flash <= 64 * 1024, f"{prec}: flash {flash} B (.vector_table+.text+.rodata) <= 65536")
    check(ram <= 8 * 1024, f"{prec}: RAM {ram} B (.data+.bss+peak stack) <= 8192")
for mode in ("paper", "compensated"):
    a, b = ips.get(("f32", mode)), ips.get(("f64", mode))
    if a is None or b is None:
        continue
    check(a <= 3000, f"{mode}: f32 {a:.1f} instructions per step <= 3000")
    check(b >= 5 * a, f"{mode}: f64 {b:.1f} instructions per step, {b / a:.1f}x f32 (>= 5x)")
if failures:
    sys.exit(f"firmware: {len(failures)} check(s) failed")
print("firmware: every check passed")
PY
