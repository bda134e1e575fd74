#!/usr/bin/env bash
# Builds the no_std probe with panic = "abort" and shows that the archive needs no std:
# it defines no std symbol and its only undefined symbols are the C memory routines
# every target provides (memcpy & co.). Then it runs the self-test, and a deliberate panic
# that must stop the program (the panic handler traps) instead of hanging it; both run
# under a timeout, so a hang fails within seconds.
set -euo pipefail
cd "$(dirname "$0")/../.."
target="${CARGO_TARGET_DIR:-target}/probe"
cargo build --release --manifest-path runtime/probe/Cargo.toml --target-dir "$target"
lib="$target/release/libawda_probe.a"
# readelf, not nm: binutils' nm trips over rustc's objects through its LTO plugin.
if readelf -sW "$lib" | awk '{print $8}' | grep '_ZN3std' >/dev/null; then
    echo "probe: std symbols found in $lib" >&2
    exit 1
fi
# Resolve the archive's members against each other; what stays undefined is what a
# firmware image would have to provide.
obj=$(mktemp --suffix=.o)
trap 'rm -f "$obj"' EXIT
ld -r --whole-archive "$lib" -o "$obj"
undefined=$(readelf -sW "$obj" | awk '$7 == "UND" && $8 != "" {print $8}' | sort -u | grep -v -E '^(memcpy|memmove|memset|memcmp|bcmp|strlen)$' || true)
if [ -n "$undefined" ]; then
    echo "probe: unexpected undefined symbols:" >&2
    echo "$undefined" >&2
    exit 1
fi
symbols=$(readelf -sW "$obj")
grep -q ' GLOBAL DEFAULT .* awda_probe_selftest$' <<<"$symbols" || { echo "probe: entry point missing" >&2; exit 1; }
grep -q ' GLOBAL DEFAULT .* awda_probe_panic_selftest$' <<<"$symbols" || { echo "probe: panic entry point missing" >&2; exit 1; }
# Run the firmware path once from C (the C program brings libc's memcpy, nothing else),
# under a timeout: a panic traps (a failure), and a hang of any kind fails too.
LIMIT=10
exe=$(mktemp)
panics=$(mktemp)
trap 'rm -f "$obj" "$exe" "$panics"' EXIT
printf 'int awda_probe_selftest(void);\nint main(void) { return awda_probe_selftest() != 0; }\n' |
    cc -x c - -x none "$lib" -o "$exe"
status=0
{ timeout -k 2 "$LIMIT" "$exe"; } 2>/dev/null || status=$?
case $status in
    0) ;;
    124|137) echo "probe: selftest hung (killed after ${LIMIT} s)" >&2; exit 1 ;;
    *) echo "probe: selftest failed (exit status $status)" >&2; exit 1 ;;
esac
# A panic must stop the program with a failure, within seconds: an index out of bounds.
printf 'int awda_probe_panic_selftest(unsigned long);\nint main(void) { return awda_probe_panic_selftest(7) * 0; }\n' |
    cc -x c - -x none "$lib" -o "$panics"
status=0
{ timeout -k 2 "$LIMIT" "$panics"; } 2>/dev/null || status=$?
case $status in
    0) echo "probe: a panic returned normally" >&2; exit 1 ;;
    124|137) echo "probe: a panic hung the program (killed after ${LIMIT} s)" >&2; exit 1 ;;
    *) echo "probe: a panic stops the program (exit status $status)" ;;
esac
echo "probe: $lib links without std ($(du -h "$lib" | cut -f1))"
