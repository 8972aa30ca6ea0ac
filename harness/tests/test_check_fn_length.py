"""harness/tools/check_fn_length.py on made-up files: it finds a function one line over the limit
(braces in strings and comments not counted), not one at the limit, and skips `#[cfg(test)]`
modules and declarations without a body."""
import importlib.util
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "harness" / "tools" / "check_fn_length.py"
spec = importlib.util.spec_from_file_location("check_fn_length", TOOL)
C = importlib.util.module_from_spec(spec)
spec.loader.exec_module(C)


def _rust_fn(name, n_lines, indent=""):
    """A Rust function of exactly `n_lines` lines (fn line and closing brace included)."""
    body = [f'{indent}    let s = "}}{{"; // {{ a brace in a comment' for _ in range(n_lines - 2)]
    return [f"{indent}pub fn {name}() {{", *body, f"{indent}}}"]


def test_rust_functions_over_the_limit_are_found(tmp_path):
    lines = [*_rust_fn("at_limit", 80), *_rust_fn("over", 81), "fn decl();",
             "#[cfg(test)]", "mod tests {", *_rust_fn("long_test", 120, "    "), "}"]
    f = tmp_path / "a.rs"
    f.write_text("\n".join(lines) + "\n")
    found = C.rust_long_fns(f, 80)
    assert [(name, n) for _, _, name, n in found] == [("over", 81)]
    assert found[0][1] == 81  # its line: after the 80-line function


def test_python_functions_over_the_limit_are_found(tmp_path):
    f = tmp_path / "a.py"
    body = "\n".join("    x = 1" for _ in range(80))
    f.write_text(f"def short():\n    return 1\n\n\ndef long():\n{body}\n")
    assert [(name, n) for _, _, name, n in C.python_long_fns(f, 80)] == [("long", 81)]
