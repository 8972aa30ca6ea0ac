#!/usr/bin/env python3
"""The module structure of the Rust crates: no `#[path]` include and no module circle.

For every crate of the workspace (each package's library and each of its binaries, as its
Cargo.toml names them), the module tree is read from the `mod NAME;` declarations, and each
module's references to another module of the same crate become edges: its `use` statements
(`use crate::…`, `use super::…`, `use self::…`, a child's `use config::…`) and the same paths
written in code (`crate::mcap_log::run(…)`, `setup::handshake(…)`). A path names the longest
prefix of it that is a module (`crate::a::Item` → `a`; an item of the crate root → the root);
a path through a module's `pub use` of an item names the module that `pub use` names (so a
facade's re-exports lead to where the item lives). Comments and string literals are skipped
(an intra-doc link is no dependency); an inline module (`mod tests { … }`) belongs to the
module it sits in.

A module and the modules inside it are one unit here: a child's `super::Item` and its parent's
use of the child are containment, not a dependency between peers, so they make no edge
(`--strict` counts them too). A cycle of the remaining edges is a module circle. Any `#[path =
…]` attribute under a package's `src/` is refused as well: code two crates share is a module
of the library, not a file included twice.

Exit 0 when clean; 1 naming each `#[path]` (file:line) and each circle (its modules and the
file:line of one reference per edge); 2 when it cannot read the layout. Each run first checks
itself on a small made-up workspace with known circles and a `#[path]` and stops when it does
not find exactly those (the check cannot pass by reading nothing).

    python harness/tools/check_modules.py [--root DIR] [--strict]
"""
from __future__ import annotations

import argparse
import re
import sys
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
VIS = r"(?:pub(?:\s*\([^)]*\))?\s+)?"
ATTRS = r"(?:#\[[^\]]*\]\s*)*"
MOD_DECL = re.compile(rf"^\s*{ATTRS}{VIS}mod\s+({IDENT})\s*;")
MOD_INLINE = re.compile(rf"^\s*{ATTRS}{VIS}mod\s+({IDENT})\s*\{{")
PATH_ATTR = re.compile(r"#\[\s*path\s*=")
# A path of identifiers joined by `::` that does not continue another path.
PATH = re.compile(rf"(?<![A-Za-z0-9_:$])({IDENT}(?:\s*::\s*{IDENT})+)")
USE_STMT = re.compile(rf"(?<![A-Za-z0-9_])(pub(?:\s*\([^)]*\))?\s+)?use\s+([^;]+);", re.S)
RAW_STR = re.compile(r'(?<![A-Za-z0-9_])b?r(#*)"')
CHAR_LIT = re.compile(r"'(?:\\.|[^\\'\n])'")


def strip_comments(text: str) -> list[str]:
    """The lines of `text` without comments and with string and char literals emptied (line
    numbers kept)."""
    out: list[str] = []
    buf: list[str] = []
    i, n, depth = 0, len(text), 0

    def skip_to(j: int) -> None:
        nonlocal i, buf
        for c in text[i:j]:
            if c == "\n":
                out.append("".join(buf))
                buf = []
        i = j

    while i < n:
        if depth:
            if text.startswith("*/", i):
                depth, i = depth - 1, i + 2
            elif text.startswith("/*", i):
                depth, i = depth + 1, i + 2
            else:
                skip_to(i + 1)
            continue
        if text.startswith("//", i):
            j = text.find("\n", i)
            skip_to(n if j < 0 else j)
            continue
        if text.startswith("/*", i):
            depth, i = 1, i + 2
            continue
        raw = RAW_STR.match(text, i)
        if raw:
            close = '"' + raw.group(1)
            j = text.find(close, raw.end())
            buf.append('""')
            skip_to(n if j < 0 else j + len(close))
            continue
        c = text[i]
        char = CHAR_LIT.match(text, i) if c == "'" else None
        if char:  # a char literal; a lifetime `'a` has no closing quote
            buf.append("' '")
            i = char.end()
            continue
        if c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            buf.append('""')
            skip_to(min(j + 1, n))
            continue
        if c == "\n":
            out.append("".join(buf))
            buf = []
        else:
            buf.append(c)
        i += 1
    out.append("".join(buf))
    return out


@dataclass
class Module:
    path: tuple[str, ...]  # () = the crate root
    file: Path
    lines: list[str] = field(default_factory=list)
    children: dict[str, "Module"] = field(default_factory=dict)
    # `pub use` of an item: the name it binds here → the module the `pub use` names.
    reexports: dict[str, tuple[str, ...]] = field(default_factory=dict)


@dataclass
class Crate:
    name: str
    root: Module
    modules: dict[tuple[str, ...], Module] = field(default_factory=dict)


class LayoutError(Exception):
    pass


def child_dir(m: Module) -> Path:
    """Where the files of `m`'s child modules live."""
    if not m.path or m.file.name == "mod.rs":
        return m.file.parent
    return m.file.parent / m.file.stem


PATH_VALUE = re.compile(r'#\[\s*path\s*=\s*"([^"]+)"\s*\]')


def load_tree(crate: Crate, m: Module) -> None:
    raw = m.file.read_text().split("\n")
    m.lines = strip_comments(m.file.read_text())
    crate.modules[m.path] = m
    for no, line in enumerate(m.lines, 1):
        d = MOD_DECL.match(line)
        if not d:
            continue
        name = d.group(1)
        base = child_dir(m)
        cands = [base / f"{name}.rs", base / name / "mod.rs"]
        # `#[path = "…"]` on the declaration (refused by `path_attrs`; followed to read on).
        k = no - 1
        while k >= 0 and (k == no - 1 or raw[k].strip().startswith("#[")):
            pv = PATH_VALUE.search(raw[k])
            if pv:
                cands = [m.file.parent / pv.group(1)]
                break
            k -= 1
        found = [c for c in cands if c.is_file()]
        if not found:
            raise LayoutError(f"{m.file}:{no}: `mod {name};`: no {cands[0]} or {cands[1]}")
        c = Module(m.path + (name,), found[0])
        m.children[name] = c
        load_tree(crate, c)


def module_at(crate: Crate, parts: list[str], here: tuple[str, ...]) -> tuple[str, ...] | None:
    """The module a path names from module `here`, or None when the path leaves the crate
    (another crate, a type, a variant, a local item)."""
    if not parts:
        return None
    k = 0
    if parts[0] == "crate":
        target: tuple[str, ...] = ()
        k = 1
    elif parts[0] in ("self", "super"):
        target = here
        while k < len(parts) and parts[k] in ("self", "super"):
            if parts[k] == "super":
                if not target:
                    return None
                target = target[:-1]
            k += 1
    elif parts[0] in crate.modules[here].children:
        target, k = here + (parts[0],), 1
    else:
        return None
    for name in parts[k:]:
        if target + (name,) in crate.modules:
            target = target + (name,)
            continue
        seen: set[tuple[str, ...]] = set()
        while name in crate.modules[target].reexports and target not in seen:
            seen.add(target)
            target = crate.modules[target].reexports[name]
        break
    return target


def use_paths(tree: str) -> list[tuple[list[str], str]]:
    """The paths of a use tree (`a::{b, c::{d as e}, self, *}`), each with the name it binds
    (`*` for a glob: its path is the module's)."""
    out: list[tuple[list[str], str]] = []

    def walk(prefix: list[str], t: str) -> None:
        if t.startswith("{"):
            depth, cur, parts = 0, "", []
            for c in t[1:-1]:
                if c == "," and depth == 0:
                    parts.append(cur)
                    cur = ""
                    continue
                depth += (c == "{") - (c == "}")
                cur += c
            parts.append(cur)
            for x in parts:
                if x:
                    walk(prefix, x)
            return
        if "{" in t:
            i = t.index("{")
            walk(prefix + [x for x in t[:i].split("::") if x], t[i:])
            return
        path, _, alias = t.partition(" as ")
        segs = [x for x in path.replace(" ", "").split("::") if x]
        if segs == ["self"]:
            segs = []
        full = prefix + segs
        if full and full[-1] == "*":
            out.append((full[:-1], "*"))
        elif full:
            out.append((full, alias.strip() or full[-1]))

    walk([], re.sub(r"\s*(::|,|\{|\})\s*", r"\1", tree.strip()))
    return out


def inline_levels(lines: list[str]) -> list[int]:
    """For each line, how many inline modules (`mod x { … }`) it sits in."""
    levels, stack, depth = [], [], 0
    for line in lines:
        if MOD_INLINE.match(line):
            stack.append(depth)
        levels.append(len(stack))
        depth += line.count("{") - line.count("}")
        while stack and depth <= stack[-1]:
            stack.pop()
    return levels


def in_file_module(parts: list[str], levels: int) -> list[str]:
    """A path written `levels` inline modules deep, as its file's module reads it: leading
    `super`s first leave the inline modules; what stays inside them names nothing here."""
    while levels and parts and parts[0] == "super":
        parts, levels = parts[1:], levels - 1
    if levels == 0:
        return parts
    return parts if parts and parts[0] in ("crate", "super") else []


def uses(m: Module) -> tuple[list[tuple[bool, list[str], str, int]], list[str]]:
    """`m`'s use statements as (pub, path, bound name, line) and its lines without them."""
    text = "\n".join(m.lines)
    out = []
    for mo in USE_STMT.finditer(text):
        no = text.count("\n", 0, mo.start()) + 1
        for path, bound in use_paths(mo.group(2)):
            out.append((bool(mo.group(1)), path, bound, no))
    rest = USE_STMT.sub(lambda mo: re.sub(r"[^\n]", " ", mo.group(0)), text)
    return out, rest.split("\n")


def read_reexports(crate: Crate) -> None:
    """Each module's `pub use` of an item: the name → the module the `pub use` names."""
    for m in crate.modules.values():
        for public, path, bound, _ in uses(m)[0]:
            if not public or bound == "*" or len(path) < 2:
                continue
            t = module_at(crate, path[:-1], m.path)
            if t is not None and t != m.path and t + (path[-1],) not in crate.modules:
                m.reexports.setdefault(bound, t)


def related(a: tuple, b: tuple) -> bool:
    """One module inside the other (or the same)."""
    n = min(len(a), len(b))
    return a[:n] == b[:n]


def edges_of(crate: Crate, m: Module, strict: bool) -> dict[tuple[str, ...], tuple[Path, int]]:
    """Module `m`'s references to other modules of its crate: target → (file, line) of the
    first. Without `strict`, none to the modules it is in or that are in it."""
    out: dict[tuple[str, ...], tuple[Path, int]] = {}
    levels = inline_levels(m.lines)

    def add(parts: list[str], no: int) -> None:
        parts = in_file_module(parts, levels[no - 1])
        t = module_at(crate, parts, m.path) if parts else None
        if t is None or t == m.path or t in out:
            return
        if strict or not related(t, m.path):
            out[t] = (m.file, no)

    stmts, rest = uses(m)
    for _, path, bound, no in stmts:
        add(path if bound == "*" else path, no)
    for no, line in enumerate(rest, 1):
        for mo in PATH.finditer(line):
            add([p.strip() for p in mo.group(1).split("::")], no)
    return out


def find_cycles(graph: dict[tuple, dict[tuple, tuple[Path, int]]]) -> list[tuple[list, list]]:
    """One circle through each strongly connected component of more than one module
    (Tarjan's components; the circle: the shortest way back to the component's first
    module), with the component's modules."""
    index: dict[tuple, int] = {}
    low: dict[tuple, int] = {}
    on: set[tuple] = set()
    st: list[tuple] = []
    comps: list[list[tuple]] = []

    def strong(v: tuple) -> None:
        index[v] = low[v] = len(index)
        st.append(v)
        on.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = st.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(comp)

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            strong(v)
    cycles = []
    for comp in comps:
        inside, start = set(comp), min(comp)
        prev: dict[tuple, tuple] = {}
        frontier, last = [start], None
        while frontier and last is None:
            nxt = []
            for v in frontier:
                for w in sorted(graph.get(v, {})):
                    if w == start and last is None:
                        last = v
                    elif w in inside and w not in prev and w != start:
                        prev[w] = v
                        nxt.append(w)
            frontier = nxt
        path = [last]
        while path[-1] != start:
            path.append(prev[path[-1]])
        cycles.append((path[::-1] + [start], sorted(comp)))
    return cycles


def members(root: Path) -> list[Path]:
    ws = tomllib.loads((root / "Cargo.toml").read_text())
    return [(root / m).resolve() for m in ws.get("workspace", {}).get("members", ["."])]


def crates_of(root: Path) -> list[Crate]:
    """Every library and binary crate of the workspace at `root`."""
    crates = []
    for pdir in members(root):
        manifest = tomllib.loads((pdir / "Cargo.toml").read_text())
        pkg = manifest.get("package", {}).get("name", pdir.name)
        roots = []
        lib = pdir / manifest.get("lib", {}).get("path", "src/lib.rs")
        if lib.is_file():
            roots.append((f"{pkg} (lib)", lib))
        bins = manifest.get("bin", [])
        for b in bins:
            roots.append((f"{pkg} bin {b['name']}", pdir / b["path"]))
        if not bins and (pdir / "src/main.rs").is_file():
            roots.append((f"{pkg} bin", pdir / "src/main.rs"))
        for name, f in roots:
            if not f.is_file():
                raise LayoutError(f"{name}: no root file {f}")
            c = Crate(name, Module((), f))
            load_tree(c, c.root)
            read_reexports(c)
            crates.append(c)
    return crates


def path_attrs(root: Path) -> list[str]:
    """Every `#[path = …]` under a package's `src/`."""
    hits = []
    for pdir in members(root):
        for f in sorted((pdir / "src").rglob("*.rs")):
            for no, line in enumerate(strip_comments(f.read_text()), 1):
                if PATH_ATTR.search(line):
                    hits.append(f"{f.relative_to(root)}:{no}")
    return hits


def name(p: tuple) -> str:
    return "crate" if not p else "crate::" + "::".join(p)


def check(root: Path, strict: bool = False) -> tuple[list[str], int]:
    """The problems of the workspace at `root` (empty: clean) and the modules read."""
    problems = [f"{h}: #[path] include (make it a module of the library)" for h in path_attrs(root)]
    crates = crates_of(root)
    for c in crates:
        graph = {p: edges_of(c, m, strict) for p, m in c.modules.items()}
        for cyc, comp in find_cycles(graph):
            steps = []
            for a, b in zip(cyc, cyc[1:]):
                f, no = graph[a][b]
                steps.append(f"{name(a)} → {name(b)} ({f.relative_to(root)}:{no})")
            others = [name(x) for x in comp if x not in cyc]
            more = f" (and {', '.join(others)} on circles with them)" if others else ""
            problems.append(f"{c.name}: module circle: " + "; ".join(steps) + more)
    return problems, sum(len(c.modules) for c in crates)


# A workspace with a known circle in its library (through a facade's `pub use`), one in a
# binary (a use group and an inline path), a `#[path]`, and references that are no edge (a
# comment, a string, an inline test module's `use super::*`, a child using its parent).
FIXTURE = {
    "Cargo.toml": '[workspace]\nmembers = ["."]\n[package]\nname = "t"\n'
    '[[bin]]\nname = "b"\npath = "src/bin/b/main.rs"\n',
    "src/lib.rs": 'pub mod a;\npub mod b;\npub mod d;\npub mod e;\n// crate::d::Q in a comment\n'
    'const S: &str = "crate::d::Q";\n',
    "src/a.rs": "use crate::b::X;\npub struct Y;\n#[cfg(test)]\nmod tests {\n"
    "    use super::*;\n    use super::super::d::Q;\n}\n",
    "src/b/mod.rs": "pub mod c;\npub use c::X;\npub struct P;\n",
    "src/b/c.rs": "pub struct X;\nfn f() -> crate::a::Y { let _ = super::P; super::super::a::Y }\n",
    "src/d.rs": "pub struct Q;\n",
    "src/e/mod.rs": "mod f;\npub struct K;\nfn g() { f::h() }\n",
    "src/e/f.rs": "pub fn h() { let _ = super::K; }\n",
    "src/bin/b/main.rs": '#[path = "../../a.rs"]\nmod shared;\nmod one;\nmod two;\nfn main() {}\n',
    "src/bin/b/shared.rs": "",
    "src/bin/b/one.rs": "use crate::{two::{Z, W as V}};\npub struct U;\n",
    "src/bin/b/two.rs": "pub struct Z;\npub struct W;\nfn g() { let _ = crate::one::U; }\n",
}


def self_test() -> None:
    """The check finds exactly the fixture's `#[path]` and its two circles (a test module's
    `use super::super::d::Q` is a → d, no circle), and `--strict` adds the parent ⇄ child
    circle of `e` and `e::f`."""
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        for rel, text in FIXTURE.items():
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            (root / rel).write_text(text)
        want = [
            "src/bin/b/main.rs:1: #[path]",
            "t (lib): module circle: crate::a → crate::b::c (src/a.rs:1); crate::b::c → crate::a",
            "t bin b: module circle: crate::one → crate::two (src/bin/b/one.rs:1); "
            "crate::two → crate::one (src/bin/b/two.rs:3)",
        ]
        for strict, n in [(False, 3), (True, 4)]:
            got, _ = check(root, strict)
            missing = [w for w in want if not any(g.startswith(w) for g in got)]
            if missing or len(got) != n:
                raise SystemExit(
                    f"check_modules: self-test failed (strict {strict}): missing {missing} in {got}"
                )
        got, _ = check(root, True)
        if not any("crate::e → crate::e::f" in g and "crate::e::f → crate::e" in g for g in got):
            raise SystemExit(f"check_modules: self-test failed: no parent ⇄ child circle: {got}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[2])
    ap.add_argument("--strict", action="store_true", help="count parent ⇄ child references too")
    args = ap.parse_args()
    self_test()
    try:
        problems, n = check(args.root, args.strict)
    except (LayoutError, OSError, tomllib.TOMLDecodeError, KeyError) as e:
        print(f"check_modules: cannot read the crates: {e}", file=sys.stderr)
        return 2
    for p in problems:
        print(f"check_modules: {p}", file=sys.stderr)
    if problems:
        print(f"check_modules: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print(f"check_modules: {n} modules: no #[path], no module circle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
