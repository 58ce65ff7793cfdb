#!/usr/bin/env bash
# The real-time rows of `rcx-emu bench` (pty: brickOS at --speed 1 with no
# link and with an idle pty; talk: a tool on the pty every 100 ms) for one or
# two builds, in alternating rounds, with the machine's load before each
# round. See docs/performance.md, "Issue 9, fourth pass".
#
#   scripts/bench-real-time.sh [ROUNDS] [OTHER_RCX_EMU]
#
# Each row runs a 10 s child; the figure is the child's CPU time (user +
# system, start-up included) over its wall time. OTHER_RCX_EMU (e.g. a build
# of the commit before a change) is run as the child by this tree's bench
# (RCX_EMU_BENCH_EXE), so both are measured by the same code.
set -euo pipefail

ROUNDS=${1:-3}
OTHER=${2:-}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
EMU=${RCX_EMU:-$ROOT/target/release/rcx-emu}
ROWS=${RCX_EMU_BENCH:-pty,talk}

[ -x "$EMU" ] || { echo "bench-real-time: build first: cargo build --release -p rcx-emu" >&2; exit 1; }
echo "# $(date -u '+%F %T') UTC, $(nproc) cores, rows $ROWS"
for round in $(seq "$ROUNDS"); do
    for exe in "$EMU" ${OTHER:+"$OTHER"}; do
        echo "## round $round: $exe (load $(cut -d' ' -f1-3 /proc/loadavg))"
        RCX_EMU_BENCH=$ROWS RCX_EMU_BENCH_EXE=$exe "$EMU" bench
    done
done
