"""Reads N `data:` events from a Server-Sent Events URL (stdlib only) and prints them
as one JSON list; exits 1 if the stream ends first. Used where the test process cannot
reach the server itself (the ground's network namespace)."""
import json
import sys
import urllib.request

url, n = sys.argv[1], int(sys.argv[2])
events = []
with urllib.request.urlopen(url, timeout=30) as stream:
    for raw in stream:
        line = raw.decode("utf-8").rstrip("\r\n")
        if line.startswith("data: "):
            events.append(json.loads(line[len("data: "):]))
            if len(events) >= n:
                break
print(json.dumps(events))
sys.exit(0 if len(events) >= n else 1)
