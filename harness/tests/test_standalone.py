"""The project stands alone: no tracked file refers to a directory beside the checkout (the
session's shared notes), and every reference to the specification (`method.md §N`,
`method.md (N)`) or the facts page (`facts.md "Heading"`) names a section, an equation or a
heading that docs/method.md / docs/facts.md have."""
import os
import re
import subprocess

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
# Built from pieces so that this file does not match itself.
OUTSIDE = re.compile(r"\.\./" + "shared" + r"\b|\b" + "shared" + r"/(docs|models|seed)/")
SECTION = re.compile(r"method\.md\s*§\s*(\d+)(?:\s*[–-]\s*(\d+))?")
EQUATION = re.compile(r"method\.md\s*\((\d+)\)(?:\s*[–-]\s*\((\d+)\))?")
FACTS_HEADING = re.compile(r'facts\.md ?"([^"\n]+)"')
TEXT = (".rs", ".py", ".md", ".toml", ".sh", ".txt", ".json", ".csv", ".cpp", ".hpp", ".yml", ".yaml", "")


def tracked_texts():
    """(path, text) of every tracked text file (git ls-files; binary and lock files left out)."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    for rel in out.split("\0"):
        if not rel or rel.endswith(".lock") or os.path.splitext(rel)[1] not in TEXT:
            continue
        path = os.path.join(ROOT, rel)
        if not os.path.isfile(path):
            continue
        try:
            with open(path, encoding="utf-8") as fh:
                yield rel, fh.read()
        except UnicodeDecodeError:
            continue


def read(rel):
    with open(os.path.join(ROOT, rel), encoding="utf-8") as fh:
        return fh.read()


def test_nothing_refers_outside_the_checkout():
    hits = [f"{rel}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)}"
            for rel, text in tracked_texts() for m in OUTSIDE.finditer(text)]
    assert not hits, "references outside the repository:\n" + "\n".join(hits)


def test_references_to_the_method_and_the_facts_resolve():
    method, facts = read("docs/method.md"), read("docs/facts.md")
    sections = {int(n) for n in re.findall(r"^## (\d+)\. ", method, flags=re.M)}
    equations = {int(n) for n in re.findall(r"\((\d+)\)", method)}
    headings = re.findall(r"^#+ (.+)$", facts, flags=re.M)
    assert sections == set(range(1, 11)) and set(range(1, 23)) <= equations
    bad = []
    for rel, text in tracked_texts():
        if rel == "harness/tests/test_standalone.py":  # its docstring quotes the patterns
            continue
        for pattern, known in ((SECTION, sections), (EQUATION, set(range(1, 23)))):
            for m in pattern.finditer(text):
                nums = [int(g) for g in m.groups() if g]
                if not all(n in known for n in nums):
                    bad.append(f"{rel}: {m.group(0)}")
        for m in FACTS_HEADING.finditer(text):
            if not any(h.startswith(m.group(1)) for h in headings):
                bad.append(f"{rel}: {m.group(0)}")
    assert not bad, "references to docs/method.md or docs/facts.md that name nothing there:\n" + "\n".join(bad)
