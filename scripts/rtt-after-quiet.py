#!/usr/bin/env python3
"""Alive round trips over rcx-emu's pty after a quiet stretch: start
`RCX_EMU --ir pty:LINK --speed 1` (the open ROM), then send an alive
(0x10/0x18 in turn) every GAP seconds and time the 14 bytes back (7 echo,
7 reply; 64.1 ms on the air at 2400 8O1). A GAP over 0.25 s lets the link
go quiet before each request (docs/ir-link.md §4).

    scripts/rtt-after-quiet.py [RCX_EMU] [GAP] [COUNT]
"""
import os
import select
import subprocess
import sys
import tempfile
import termios
import time

emu = sys.argv[1] if len(sys.argv) > 1 else "target/release/rcx-emu"
gap = float(sys.argv[2]) if len(sys.argv) > 2 else 0.4
count = int(sys.argv[3]) if len(sys.argv) > 3 else 15
ALIVE = [bytes.fromhex("55ff0010ef10ef"), bytes.fromhex("55ff0018e718e7")]

with tempfile.TemporaryDirectory() as d:
    link = os.path.join(d, "rcx")
    child = subprocess.Popen(
        [emu, "--ir", "pty:" + link, "--speed", "1", "--for", f"{gap * count + 5}s"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 10
        while not os.path.exists(link):
            if time.time() > deadline:
                sys.exit("rtt-after-quiet: the emulator did not open its pty")
            time.sleep(0.01)
        fd = os.open(link, os.O_RDWR | os.O_NOCTTY)
        t = termios.tcgetattr(fd)
        t[0] = t[1] = t[3] = 0
        t[2] = termios.CREAD | termios.CLOCAL | termios.CS8 | termios.PARENB | termios.PARODD
        t[4] = t[5] = termios.B2400
        termios.tcsetattr(fd, termios.TCSANOW, t)
        time.sleep(1)
        rtts = []
        for i in range(count):
            time.sleep(gap)
            os.write(fd, ALIVE[i % 2])
            t0 = time.time()
            got = b""
            while len(got) < 14 and time.time() - t0 < 2:
                if select.select([fd], [], [], 0.5)[0]:
                    got += os.read(fd, 64)
            if len(got) >= 14:
                rtts.append((time.time() - t0) * 1000)
        os.close(fd)
    finally:
        child.terminate()
        child.wait()
rtts.sort()
if not rtts:
    sys.exit("rtt-after-quiet: no exchange completed")
print(f"{emu}, gap {gap} s: {len(rtts)} of {count} exchanges: min {rtts[0]:.1f} ms, "
      f"median {rtts[len(rtts) // 2]:.1f} ms, max {rtts[-1]:.1f} ms")
