#!/usr/bin/env bash
# Side-by-side speed of rcx-emu and brickEmu's C core on one CPU-bound ROM
# (scripts/cpu-loop.s: 2.62e9 states of a seven-instruction loop from
# on-chip ROM, then a motor write). See docs/performance.md, "brickEmu side by side".
#
#   scripts/bench-brickemu.sh [ROUNDS]
#
# BRICKEMU_SRC  brickEmu source tree (default /work/brickemu-src; a clone of
#               github.com/BrickBot/brickEmu). It is copied, never modified,
#               and only built and run here: its code is not read for ours.
# BUILD_DIR     where the copy is built (default target/brickemu, git-ignored).
# OUTER         outer passes of the loop (default 2000: 2000 x 65535 x 20 states).
# RCX_EMU_FEATURES  cargo features of the rcx-emu build (e.g. jit).
#
# brickEmu is built as the issue says: SLOW_DOWN 0 in peripherals.h and
# `make emu CFLAGS='-std=gnu89 -O2 -w'` (no -pg, its C core). It reports
# motor changes as "M<port>,<dir>,<power>" lines to a GUI server; the script
# plays that server and stops brickEmu at the first motor line. rcx-emu runs
# the same ROM with --speed max until just after the same write. Rounds
# alternate the two programs, and each figure is wall time and the process's
# CPU time (user + system), which stays comparable on a loaded machine.
set -euo pipefail

ROUNDS=${1:-2}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BRICKEMU_SRC=${BRICKEMU_SRC:-/work/brickemu-src}
BUILD_DIR=${BUILD_DIR:-$ROOT/target/brickemu}
OUTER=${OUTER:-2000}
BE_CFLAGS='-std=gnu89 -O2 -w'

[ -x /usr/bin/time ] || { echo "bench-brickemu: GNU time (/usr/bin/time) is needed" >&2; exit 1; }
for tool in h8300-hms-as h8300-hms-ld h8300-hms-objcopy gcc make python3; do
    command -v "$tool" >/dev/null || { echo "bench-brickemu: $tool is needed" >&2; exit 1; }
done
[ -f "$BRICKEMU_SRC/peripherals.h" ] || {
    echo "bench-brickemu: no brickEmu source at $BRICKEMU_SRC (set BRICKEMU_SRC)" >&2; exit 1; }

# 1. brickEmu, unthrottled, from a fresh copy.
rm -rf "$BUILD_DIR/src"
mkdir -p "$BUILD_DIR"
cp -a "$BRICKEMU_SRC/." "$BUILD_DIR/src/"
sed -i 's/^#define SLOW_DOWN .*/#define SLOW_DOWN 0/' "$BUILD_DIR/src/peripherals.h"
grep -q '^#define SLOW_DOWN 0' "$BUILD_DIR/src/peripherals.h"
(cd "$BUILD_DIR/src" && make clean >/dev/null 2>&1 || true
 make emu ir-server CFLAGS="$BE_CFLAGS" > "$BUILD_DIR/build.log" 2>&1) || {
    echo "bench-brickemu: brickEmu build failed, see $BUILD_DIR/build.log" >&2; exit 1; }

# 2. The ROM.
h8300-hms-as --defsym OUTER="$OUTER" -o "$BUILD_DIR/cpu-loop.o" "$ROOT/scripts/cpu-loop.s"
h8300-hms-ld -Ttext=0 -e 0 -o "$BUILD_DIR/cpu-loop.elf" "$BUILD_DIR/cpu-loop.o"
h8300-hms-objcopy -O srec "$BUILD_DIR/cpu-loop.elf" "$BUILD_DIR/cpu-loop.srec"
ROM=$BUILD_DIR/cpu-loop.srec
# 20 states per inner pass; the motor write comes ~2400 states later and
# rcx-emu reports it at the end of its 32 ms measuring window (the CPU sleeps then).
STATES=$(( OUTER * 65535 * 20 + 1000000 ))

# 3. rcx-emu, default release build (RCX_EMU_FEATURES=jit: with the JIT).
(cd "$ROOT" && cargo build --release -q -p rcx-emu ${RCX_EMU_FEATURES:+--features "$RCX_EMU_FEATURES"})
RCX=$ROOT/target/release/rcx-emu

echo "== machine"
echo "date:     $(date -u '+%Y-%m-%d %H:%M:%S UTC')"
echo "cpu:      $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //') ($(nproc) cores)"
echo "load:     $(cut -d' ' -f1-3 /proc/loadavg)"
echo "gcc:      $(gcc --version | head -1), brickEmu CFLAGS='$BE_CFLAGS', SLOW_DOWN 0"
echo "rustc:    $(rustc -V), cargo build --release (workspace profile)"
echo "rom:      scripts/cpu-loop.s, OUTER=$OUTER ($(( OUTER * 65535 * 20 )) states in the loop)"

# brickEmu until its first motor line: wall and CPU seconds.
run_brickemu() {
    python3 - "$BUILD_DIR/src" "$ROM" <<'PY'
import os, socket, subprocess, sys, time
src, rom = sys.argv[1], sys.argv[2]
srv = socket.socket()
srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
srv.bind(("127.0.0.1", 0))
srv.listen(1)
t0 = time.monotonic()
p = subprocess.Popen(["./emu", "-rom", rom, "-guiserverport", str(srv.getsockname()[1])],
                     cwd=src, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
try:
    srv.settimeout(60)
    conn, _ = srv.accept()
    conn.settimeout(600)
    buf = b""
    while b"\nM" not in b"\n" + buf:
        chunk = conn.recv(4096)
        if not chunk:
            sys.exit("brickEmu closed the GUI connection before a motor line")
        buf += chunk
    wall = time.monotonic() - t0
    with open(f"/proc/{p.pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    cpu = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
finally:
    p.kill()
    p.wait()
print(f"{wall:.3f} {cpu:.3f}")
PY
}

# rcx-emu until just after the same write: wall and CPU seconds, and the motor event.
run_rcx() {
    local out=$BUILD_DIR/rcx-events.jsonl t0 t1
    t0=$(date +%s.%N)
    /usr/bin/time -o "$BUILD_DIR/rcx-time.txt" -f '%U %S' "$RCX" --rom "$ROM" --speed max \
        --for "${STATES}states" --events "$out" >/dev/null 2>&1
    t1=$(date +%s.%N)
    grep -q '"kind":"motor"' "$out" || { echo "rcx-emu: no motor event" >&2; exit 1; }
    python3 -c "import sys; u,s=map(float,sys.argv[3].split()); print(f'{float(sys.argv[2])-float(sys.argv[1]):.3f} {u+s:.3f}')" "$t0" "$t1" "$(tail -1 "$BUILD_DIR/rcx-time.txt")"
}


echo "== runs (wall s, CPU s)"
be_wall=(); be_cpu=(); rx_wall=(); rx_cpu=()
for i in $(seq 1 "$ROUNDS"); do
    read -r w c < <(run_brickemu)
    be_wall+=("$w"); be_cpu+=("$c")
    echo "round $i brickEmu: $w s wall, $c s CPU"
    read -r w c < <(run_rcx)
    rx_wall+=("$w"); rx_cpu+=("$c")
    echo "round $i rcx-emu:  $w s wall, $c s CPU"
done
# emu starts ./ir-server from the build copy; end those (and only those) by pid.
for exe in /proc/[0-9]*/exe; do
    if [ "$(readlink "$exe" 2>/dev/null)" = "$BUILD_DIR/src/ir-server" ]; then
        pid=${exe#/proc/}; pid=${pid%/exe}
        kill "$pid" 2>/dev/null || true
    fi
done

best() { printf '%s\n' "$@" | sort -g | head -1; }
bw=$(best "${be_wall[@]}"); bc=$(best "${be_cpu[@]}")
rw=$(best "${rx_wall[@]}"); rc=$(best "${rx_cpu[@]}")
echo "== best of $ROUNDS"
python3 - "$bw" "$bc" "$rw" "$rc" <<'PY'
import sys
bw, bc, rw, rc = map(float, sys.argv[1:])
print(f"brickEmu: {bw:.3f} s wall, {bc:.3f} s CPU")
print(f"rcx-emu:  {rw:.3f} s wall, {rc:.3f} s CPU")
print(f"ratio (brickEmu / rcx-emu): {bw / rw:.2f}x wall, {bc / max(rc, 1e-9):.2f}x CPU")
PY
