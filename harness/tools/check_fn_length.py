"""No function over 80 lines outside tests (the project's rule, docs/conventions.md): Rust under
src/ and ipc/src/ (without `#[cfg(test)]` modules), Python under harness/ (without
harness/tests/). A function's length is its lines from the `fn`/`def` line to its closing
brace or last statement, doc comments and attributes before it not counted.

`python3 harness/tools/check_fn_length.py [--max N]`: prints each longer function as
path:line name (lines) and exits 1 if there is one; harness/check runs it.
"""
import argparse
import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FN_RE = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+\"C\"\s+)?fn\s+(\w+)")
TEST_MOD_RE = re.compile(r"^\s*#\[cfg\(test\)\]")


def _strip(line):
    """`line` without its `//` comment and string/char literals (enough for brace counting)."""
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    return line.split("//", 1)[0]


def _block_end(lines, start):
    """Index of the line closing the first `{` block that opens at or after `start`; None if the
    item ends with `;` first (a declaration)."""
    depth, opened = 0, False
    for i in range(start, len(lines)):
        text = _strip(lines[i])
        for ch in text:
            if ch == "{":
                depth, opened = depth + 1, True
            elif ch == "}":
                depth -= 1
                if opened and depth == 0:
                    return i
            elif ch == ";" and not opened:
                return None
    return None


def rust_long_fns(path, max_lines):
    lines = path.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        if TEST_MOD_RE.match(lines[i]):
            j = i + 1
            while j < len(lines) and lines[j].strip().startswith("#["):
                j += 1
            if j < len(lines) and re.match(r"^\s*(pub\s+)?mod\s+\w+\s*\{", lines[j]):
                end = _block_end(lines, j)
                i = (end if end is not None else j) + 1
                continue
        m = FN_RE.match(lines[i])
        if m:
            end = _block_end(lines, i)
            if end is not None and end - i + 1 > max_lines:
                out.append((path, i + 1, m.group(7), end - i + 1))
        i += 1
    return out


def python_long_fns(path, max_lines):
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if n > max_lines:
                out.append((path, node.lineno, node.name, n))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max", type=int, default=80, help="longest function allowed, lines")
    args = ap.parse_args()
    found = []
    for base in ("src", "ipc/src"):
        for p in sorted((ROOT / base).rglob("*.rs")):
            found += rust_long_fns(p, args.max)
    for p in sorted((ROOT / "harness").rglob("*.py")):
        if "tests" in p.relative_to(ROOT).parts or ".venv" in p.parts:
            continue
        found += python_long_fns(p, args.max)
    for path, line, name, n in found:
        print(f"check_fn_length: {path.relative_to(ROOT)}:{line} {name}: {n} lines > {args.max}")
    n_files = "Rust under src/, ipc/src/; Python under harness/ (tests excluded)"
    print(f"check_fn_length: {len(found)} function(s) over {args.max} lines ({n_files})")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
