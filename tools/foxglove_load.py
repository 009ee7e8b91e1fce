#!/usr/bin/env python3
"""The Foxglove feed's effect on the loop: armsim, armd and `armctl view
--foxglove` on one instance, the arm stepping between two bases the whole
time, and windows of WINDOW seconds with 0 and then CLIENTS Foxglove clients
(tests/python/foxglove_client.py --all: every channel subscribed, the joint
states decoded), ROUNDS times in the same run. For each window it prints the
loop's ticks and missed deadlines (from `armctl status --json` at the window's
edges), the misses per 1000 ticks, and their ratio to the mean of the
0-client windows of the same run. Prints `uptime` before and after: the
machine is shared and loaded, and the figures move with it.

Usage (after `cargo build --workspace` and one run of tests/python/venv.sh,
which makes target/python-venv):
  python3 tools/foxglove_load.py [--bin target/debug] [--window 8]
      [--clients 5] [--rounds 2] [--bases floor,wall]
armd runs with `--rt-priority 0 --no-mlock` (SCHED_OTHER, as the tests run it).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cpu_s(pid):
    """CPU seconds (user + system) the process `pid` has used so far."""
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def status(armctl, instance):
    out = subprocess.run([armctl, "status", "--json", "--instance", instance],
                         capture_output=True, timeout=20)
    if out.returncode != 0:
        return None
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "debug"))
    ap.add_argument("--window", type=float, default=8.0)
    ap.add_argument("--clients", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--bases", default="floor,wall", help="the two bases the arm steps between")
    ap.add_argument("--rt", action="store_true",
                    help="armd with its own real-time settings (SCHED_FIFO, mlock) instead of SCHED_OTHER")
    args = ap.parse_args()
    exe = lambda name: os.path.join(args.bin, name)
    python = os.path.join(ROOT, "target", "python-venv", "bin", "python")
    client = os.path.join(ROOT, "tests", "python", "foxglove_client.py")
    instance = f"fxload-{os.getpid()}"
    out = tempfile.mkdtemp(prefix="foxglove-load-")
    print("uptime:", subprocess.check_output(["uptime"], text=True).strip())
    procs = [
        subprocess.Popen([exe("armsim"), "--instance", instance]),
        subprocess.Popen([exe("armd"), "--instance", instance, "--out", out]
                         + ([] if args.rt else ["--rt-priority", "0", "--no-mlock"]),
                         stderr=subprocess.DEVNULL),
    ]
    try:
        deadline = time.monotonic() + 60
        while (s := status(exe("armctl"), instance)) is None or s.get("phase") == "waiting-for-backend":
            if time.monotonic() > deadline:
                sys.exit("foxglove_load: the daemon did not start")
            time.sleep(0.2)
        feed = subprocess.Popen([exe("armctl"), "view", "--foxglove", "--instance", instance,
                                 "--port", "0"], stdout=subprocess.PIPE, text=True)
        procs.append(feed)
        url = next(w for w in feed.stdout.readline().split() if w.startswith("ws://"))
        bases = args.bases.split(",")
        walking = threading.Event()
        walking.set()

        def walk():
            k = 1
            while walking.is_set():
                subprocess.run([exe("armctl"), "step", bases[k % 2], "--instance", instance],
                               capture_output=True, timeout=120)
                k += 1

        walker = threading.Thread(target=walk, daemon=True)
        walker.start()
        rows = []
        for _ in range(args.rounds):
            for n in [0, args.clients]:
                clients = [subprocess.Popen([python, client, url, "1000000",
                                             str(args.window + 3), "--all"],
                                            stdout=subprocess.PIPE, text=True)
                           for _ in range(n)]
                time.sleep(1.0)
                a = status(exe("armctl"), instance)
                feed_a, clients_a = cpu_s(feed.pid), sum(cpu_s(c.pid) for c in clients)
                time.sleep(args.window)
                b = status(exe("armctl"), instance)
                feed_cpu = cpu_s(feed.pid) - feed_a
                clients_cpu = sum(cpu_s(c.pid) for c in clients) - clients_a
                taken = [json.loads(c.communicate(timeout=30)[0] or "{}").get("messages", 0)
                         for c in clients]
                ticks = b["tick"] - a["tick"]
                missed = b["missed_deadlines"] - a["missed_deadlines"]
                rows.append((n, ticks, missed, 1000.0 * missed / max(1, ticks), sum(taken),
                             feed_cpu / args.window, clients_cpu / args.window))
        walking.clear()
        base = [r[3] for r in rows if r[0] == 0]
        mean0 = sum(base) / len(base)
        print(f"armd: {'SCHED_FIFO (its own settings)' if args.rt else 'SCHED_OTHER (--rt-priority 0)'}; "
              f"windows of {args.window} s; CPU as a share of one core")
        print(f"{'clients':>7} {'ticks':>7} {'missed':>7} {'per 1000':>9} {'ratio':>6} {'ticks/s':>8} "
              f"{'msgs taken':>10} {'feed CPU':>8} {'clients CPU':>11}")
        for n, ticks, missed, per, taken, feed_cpu, clients_cpu in rows:
            ratio = per / mean0 if mean0 > 0 else float("nan")
            print(f"{n:>7} {ticks:>7} {missed:>7} {per:>9.2f} {ratio:>6.2f} {ticks / args.window:>8.1f} "
                  f"{taken:>10} {feed_cpu:>8.2f} {clients_cpu:>11.2f}")
        print(f"baseline: the mean of the 0-client windows, {mean0:.2f} missed per 1000 ticks")
        print("uptime:", subprocess.check_output(["uptime"], text=True).strip())
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


if __name__ == "__main__":
    main()
