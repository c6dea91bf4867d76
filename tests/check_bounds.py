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


def rust_test_regions(path, text):
    """(start, end) offsets of the test code in a Rust file: all of it under tests/ and
    fmu/tests/, the `#[cfg(test)]` modules elsewhere."""
    rel = os.path.relpath(path, REPO)
    if rel.startswith("tests/") or rel.startswith("fmu/tests/"):
        return [(0, len(text))]
    regions = []
    for m in re.finditer(r"#\[cfg\(test\)\]\s*(pub(\(crate\))?\s+)?mod\s+\w+\s*\{", text):
        brace = text.index("{", m.start())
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
    for start, end in rust_test_regions(path, text):
        for m in RUST_ASSERT.finditer(text, start, end):
            args = balanced(text, m.end() - 1)
            cond = condition(args)
            if not is_tolerance_check(cond):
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
