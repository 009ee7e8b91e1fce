#!/usr/bin/env python3
"""The workspace's own crate graph, from `cargo metadata`: one line per crate with the
workspace crates it depends on (normal dependencies; `--dev` adds dev-dependencies,
`--build` build-dependencies), in the order `cargo metadata` lists the members.

Run from anywhere in the workspace: `python3 tools/crate_graph.py [--dev]`.
"""
import json
import subprocess
import sys


def main() -> None:
    kinds = {None}
    if "--dev" in sys.argv:
        kinds.add("dev")
    if "--build" in sys.argv:
        kinds.add("build")
    meta = json.loads(
        subprocess.check_output(
            ["cargo", "metadata", "--no-deps", "--format-version", "1", "--offline"]
        )
    )
    ours = {p["name"] for p in meta["packages"]}
    for p in sorted(meta["packages"], key=lambda p: p["name"]):
        deps = sorted(
            {
                d["name"]
                for d in p["dependencies"]
                if d["name"] in ours and d["kind"] in kinds
            }
        )
        features = sorted(
            {
                d["name"] + "?"
                for d in p["dependencies"]
                if d["name"] in ours and d["kind"] in kinds and d.get("optional")
            }
        )
        line = f"{p['name']} -> {', '.join(deps) if deps else '(none)'}"
        if features:
            line += f"   [optional: {', '.join(features)}]"
        print(line)


if __name__ == "__main__":
    main()
