"""Drive a program in a pseudo-terminal like a person at a keyboard (stdlib only).

usage: pty_keys.py SCRIPT.json READY -- PROGRAM ARGS...

SCRIPT is a list of [seconds, keys] pairs: at each time after the program first
writes the text READY (its screen is up) the keys are typed (a key held is its press and the terminal's auto-repeats, written out as
repeated presses). Device-attribute queries (ESC [ c) are answered as a VT220
that does not speak the kitty keyboard protocol. Everything the program writes
goes to stdout; the exit code is the program's.
"""
import json
import os
import pty
import select
import sys
import time


def main() -> int:
    split = sys.argv.index("--")
    with open(sys.argv[1]) as f:
        script = sorted((float(t), k) for t, k in json.load(f))
    ready_text = sys.argv[2].encode()
    argv = sys.argv[split + 1:]
    pid, fd = pty.fork()
    if pid == 0:
        os.execvp(argv[0], argv)
    start = None
    pending = b""
    seen = b""
    out = sys.stdout.buffer
    while True:
        now = time.monotonic() - start if start is not None else -1.0
        while start is not None and script and script[0][0] <= now:
            os.write(fd, script.pop(0)[1].encode())
        wait = max(0.0, min(0.01, script[0][0] - now)) if script and start else 0.05
        ready, _, _ = select.select([fd], [], [], wait)
        if ready:
            try:
                data = os.read(fd, 65536)
            except OSError:
                break
            if not data:
                break
            out.write(data)
            out.flush()
            pending = (pending + data)[-16:]
            if start is None:
                seen = (seen + data)[-4096:]
                if ready_text in seen:
                    start = time.monotonic()
            if b"\x1b[c" in pending:
                os.write(fd, b"\x1b[?62;1c")
                pending = b""
        finished, status = os.waitpid(pid, os.WNOHANG)
        if finished:
            return os.waitstatus_to_exitcode(status)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


if __name__ == "__main__":
    sys.exit(main())
