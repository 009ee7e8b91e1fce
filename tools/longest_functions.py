#!/usr/bin/env python3
"""The longest functions of the workspace's Rust sources, by lines from `fn` to its
closing brace (comments and blank lines inside count: it is what a reader scrolls).

Usage: `python3 tools/longest_functions.py [--top N] [--tests] [PATH...]`
(default: the ten longest outside tests, over every crate's `src/`, `tests/`, `benches/`
and `examples/` that git tracks; `--tests` also counts `#[cfg(test)]` modules and the
`tests/` folders). Prints `lines  file:line  path::to::fn`.

A small scanner, not a parser: comments, strings, raw strings and char literals are
blanked first, then braces are matched; each `{` is named by the item that opens it
(`mod`, `impl`, `trait`, `fn`), which gives the function's path.
"""
import re
import subprocess
import sys

ITEM = re.compile(
    r"\b(?:(mod)\s+(r#)?(\w+)|(trait)\s+(\w+)|(impl)\b(.*)|(fn)\s+(r#)?(\w+))", re.S
)


def blank(text: str) -> str:
    """Comments, strings and char literals replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)

    def keep_newlines(s: str) -> str:
        return "".join(c if c == "\n" else " " for c in s)

    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(keep_newlines(text[i:j]))
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(keep_newlines(text[i:j]))
            i = j
        elif re.match(r'b?r#*"', text[i:i + 260]) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'(b?r)(#*)"', text[i:])
            close = '"' + m.group(2)
            j = text.find(close, i + len(m.group(0)))
            j = n if j < 0 else j + len(close)
            out.append(keep_newlines(text[i:j]))
            i = j
        elif c == '"' or (c == "b" and text.startswith('b"', i)):
            j = i + (2 if c == "b" else 1)
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(keep_newlines(text[i:j + 1]))
            i = j + 1
        elif c == "'":
            # A char literal ('a', '\n', '\u{1F600}'), not a lifetime ('a).
            m = re.match(r"'(\\.[^']*|[^\\'])'", text[i:i + 12])
            if m:
                out.append(" " * len(m.group(0)))
                i += len(m.group(0))
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path: str, with_tests: bool):
    text = blank(open(path, encoding="utf-8").read())
    stack = []  # (kind, name, start_line)
    last_boundary = 0
    line = 1
    found = []
    skip_depth = None  # depth of a #[cfg(test)] module being skipped
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
        elif c in ";":
            last_boundary = i + 1
        elif c == "{":
            head = text[last_boundary:i]
            kind, name = "block", ""
            for m in ITEM.finditer(head):
                if m.group(1):
                    kind, name = "mod", m.group(3)
                elif m.group(4):
                    kind, name = "trait", m.group(5)
                elif m.group(6):
                    target = re.sub(r"<[^{}]*?>", "", m.group(7))
                    target = target.split(" where ")[0].strip()
                    target = target.split(" for ")[-1].strip()
                    kind, name = "impl", re.split(r"[\s<]", target)[0] if target else "?"
                elif m.group(8):
                    kind, name = "fn", m.group(10)
                break
            if kind in ("mod",) and re.search(r"#\[cfg\(test\)\]\s*(pub\s+)?mod\s+\w+\s*$", head) and not with_tests and skip_depth is None:
                skip_depth = len(stack)
            fn_line = line - head[head.rfind("fn "):].count("\n") if kind == "fn" else line
            stack.append((kind, name, fn_line))
            last_boundary = i + 1
        elif c == "}":
            if stack:
                kind, name, start = stack.pop()
                if kind == "fn" and skip_depth is None:
                    outer = [n for k, n, _ in stack if k in ("mod", "impl", "trait")]
                    inside_fn = any(k == "fn" for k, _, _ in stack)
                    if not inside_fn:
                        found.append((line - start + 1, path, start, "::".join(outer + [name])))
                if skip_depth is not None and len(stack) == skip_depth:
                    skip_depth = None
            last_boundary = i + 1
    return found


def main() -> None:
    args = sys.argv[1:]
    top, with_tests, paths = 10, False, []
    while args:
        a = args.pop(0)
        if a == "--top":
            top = int(args.pop(0))
        elif a == "--tests":
            with_tests = True
        else:
            paths.append(a)
    if not paths:
        files = subprocess.check_output(["git", "ls-files", "*.rs"], text=True).split()
        paths = [f for f in files if with_tests or "/tests/" not in f and not f.startswith("tests/")]
    found = []
    for p in paths:
        found.extend(functions(p, with_tests))
    found.sort(key=lambda f: (-f[0], f[1], f[2]))
    for lines, path, start, name in found[:top]:
        print(f"{lines:5}  {path}:{start}  {name}")


if __name__ == "__main__":
    main()
