#!/usr/bin/env python3
"""Fails on an accuracy assertion that bypasses the recording helpers.

Every accuracy assertion goes through tests/common/accuracy.rs (Rust: `within`, `close`,
`close_over`) or tests/accuracy.py (Python: the same names), which know the bound, record
the error achieved and fail on a stale bound (docs/development.md, "Accuracy bounds"). This
script finds the ones that do not: an `assert!`/`prop_assert!`/`assert` whose condition
compares with a tolerance (a literal like 1e-9, an `.abs()`/`abs(`, or a name like `tol`,
`err`, `rel`, `bound`, `eps`), and any `pytest.approx`, `math.isclose`, `np.isclose`,
`assert_allclose`. Wide checks on purpose (plausibility ranges, physical limits) go
through `plausible(...)`, or sit in a function whose name says `plausib`: both are exempt.
Rust: the test code is the files under tests/ and fmu/tests/, `#[cfg(test)]` modules
and functions, and `#[cfg(test)] mod name;` files; string literals, turbofish generics,
`is_err`/`unwrap_err`/`Err` and step counts (`steps`) are no tolerance; a call in an
assert! to a local closure or function named like a helper (`let close = |a, b| ...`)
is no recorded assertion.

    python3 tests/check_bounds.py          # lists each one with file:line; exit 1 if any
"""

import os
import re
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

TOLERANCE = re.compile(
    r"\d(\.\d+)?e-\d+|\.abs\(\)|\babs\(|\b\w*(tol|err|rel|bound|eps)\w*\b", re.I)
COMPARISON = re.compile(r"[^<>=!-]([<>]=?)[^<>=]")
HELPER = re.compile(r"\b(within|close|close_over|plausible)\s*\(")
PY_APPROX = re.compile(r"pytest\.approx|math\.isclose|np\.isclose|numpy\.isclose|assert_allclose")
RUST_ASSERT = re.compile(r"\b(prop_)?assert!\s*\(")
PY_ASSERT = re.compile(r"^\s*assert\b")
RUST_FN = re.compile(r"^\s*(pub(\(crate\))?\s+)?fn\s+(\w+)")
PY_DEF = re.compile(r"^\s*def\s+(\w+)")


def balanced(text, start):
    """The text from `start` (an opening parenthesis) to its match."""
    depth = 0
    for i in range(start, len(text)):
        c = text[i]
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
            if depth == 0:
                return text[start:i + 1]
    return text[start:]


def condition(macro_args):
    """An assert!'s condition: its first argument (before the message)."""
    depth = 0
    body = macro_args[1:-1]
    for i, c in enumerate(body):
        if c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
        elif c == "," and depth == 0:
            return body[:i]
        elif c == '"' and depth == 0:
            return body[:i]
    return body


def is_tolerance_check(cond):
    return bool(COMPARISON.search(" " + cond + " ")) and bool(TOLERANCE.search(cond)) \
        and not HELPER.search(cond)


# A Rust condition's parts that are not tolerances: string literals ("> 0 m/s",
# "float64<=3"), turbofish generics (`from_cdr::<T>`, `Err::<f64, _>`), the Result API
# (`is_err`, `unwrap_err`, `Err`) and step counts (`s.steps < 2_500`, a cost, not an error).
RUST_NOT_TOLERANCE = re.compile(
    r'r#*"[^"]*"#*|"(\\.|[^"\\])*"|::<[^()]*?>|\b(is_err|unwrap_err|Err|\w*steps)\b')
RUST_TEST_ITEM = re.compile(
    r"#\[cfg\(test\)\]\s*(#\[[^\]]*\]\s*)*(pub(\(crate\))?\s+)?(mod\s+\w+\s*|fn\s+\w+[^{]*)\{")
RUST_TEST_FILE_MOD = re.compile(r"#\[cfg\(test\)\]\s*(pub(\(crate\))?\s+)?mod\s+(\w+)\s*;")
# A closure or function of the file that takes a helper's name (`let close = |a, b| ...`):
# a call to it inside an assert! is no recorded assertion.
RUST_SHADOW = re.compile(r"\blet\s+(mut\s+)?(within|close|close_over|plausible)\s*=\s*(move\s*)?\||"
                         r"\bfn\s+(within|close|close_over|plausible)\s*[(<]")


def rust_test_files():
    """Files that are `#[cfg(test)] mod name;` of their parent: test code as a whole."""
    found = set()
    for root, dirs, names in (w for base in ("src", "fmu/src")
                              for w in os.walk(os.path.join(REPO, base))):
        for n in names:
            if not n.endswith(".rs"):
                continue
            path = os.path.join(root, n)
            text = open(path, encoding="utf-8").read()
            here = root if n in ("mod.rs", "lib.rs", "main.rs") else os.path.join(root, n[:-3])
            for m in RUST_TEST_FILE_MOD.finditer(text):
                for child in (m.group(3) + ".rs", os.path.join(m.group(3), "mod.rs")):
                    found.add(os.path.normpath(os.path.join(here, child)))
    return found


def rust_test_regions(path, text):
    """(start, end) offsets of the test code in a Rust file: all of it under tests/ and
    fmu/tests/ and in a `#[cfg(test)] mod name;` file, the `#[cfg(test)]` modules and
    functions elsewhere."""
    rel = os.path.relpath(path, REPO)
    if rel.startswith("tests/") or rel.startswith("fmu/tests/") or path in TEST_FILES:
        return [(0, len(text))]
    regions = []
    for m in RUST_TEST_ITEM.finditer(text):
        brace = m.end() - 1
        depth = 0
        for i in range(brace, len(text)):
            if text[i] == "{":
                depth += 1
            elif text[i] == "}":
                depth -= 1
                if depth == 0:
                    regions.append((m.start(), i))
                    break
    return regions


def enclosing(lines, lineno, pattern, group):
    for i in range(lineno - 1, -1, -1):
        m = pattern.match(lines[i])
        if m:
            return m.group(group)
    return ""


def check_rust(path):
    text = open(path, encoding="utf-8").read()
    lines = text.split("\n")
    found = []
    regions = rust_test_regions(path, text)
    shadowed = {m.group(2) or m.group(4) for s, e in regions
                for m in RUST_SHADOW.finditer(text, s, e)}
    for start, end in regions:
        for m in RUST_ASSERT.finditer(text, start, end):
            args = balanced(text, m.end() - 1)
            cond = RUST_NOT_TOLERANCE.sub(" ", condition(args))
            local = {m.group(1) for m in HELPER.finditer(cond)} & shadowed
            if not local and not is_tolerance_check(cond):
                continue
            lineno = text.count("\n", 0, m.start()) + 1
            if "plausib" in enclosing(lines, lineno, RUST_FN, 3).lower():
                continue
            found.append((lineno, " ".join(cond.split())[:100]))
    return found


def check_python(path):
    text = open(path, encoding="utf-8").read()
    lines = text.split("\n")
    found = []
    for i, line in enumerate(lines):
        code = line.split("#", 1)[0]
        stmt = None
        if PY_APPROX.search(code):
            stmt = code
        elif PY_ASSERT.match(code):
            # The whole statement: continued while parentheses are open.
            stmt, j = code, i
            while stmt.count("(") > stmt.count(")") and j + 1 < len(lines):
                j += 1
                stmt += " " + lines[j].split("#", 1)[0]
            cond = re.sub(r"^\s*assert\s+", "", stmt)
            cond = cond.split(", f\"")[0].split(", \"")[0]
            if not is_tolerance_check(cond):
                stmt = None
        if stmt is None or HELPER.search(stmt):
            continue
        if "plausib" in enclosing(lines, i + 1, PY_DEF, 1).lower():
            continue
        found.append((i + 1, " ".join(stmt.split())[:100]))
    return found


def files():
    for base, exts in (("tests", (".rs", ".py")), ("src", (".rs",)), ("fmu", (".rs", ".py"))):
        for root, dirs, names in os.walk(os.path.join(REPO, base)):
            dirs[:] = [d for d in dirs if d not in ("target", "__pycache__", "faultnet")]
            for n in sorted(names):
                if n.endswith(exts) and n not in ("check_bounds.py", "accuracy.py", "accuracy.rs"):
                    yield os.path.join(root, n)


TEST_FILES = rust_test_files()


def main():
    total = 0
    for path in files():
        found = check_rust(path) if path.endswith(".rs") else check_python(path)
        for lineno, what in found:
            print(f"{os.path.relpath(path, REPO)}:{lineno}: {what}")
        total += len(found)
    print(f"{total} accuracy assertions bypass the recording helpers")
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
