#!/usr/bin/env python3
"""The accuracy report: every recorded assertion's bound against the error it achieved.

Reads every `target/accuracy/*.tsv`, which the recording helpers write as the tests run
(tests/common/accuracy.rs: `<test binary>.tsv` per cargo test binary; tests/accuracy.py:
`pytest-<pid>.tsv` per pytest process), one line per assertion: test, what, kind
(accuracy or plausible), achieved, bound, ratio. Writes `target/accuracy/report.md`, one
row per assertion sorted by bound/achieved ratio (the loosest first), with the counts per
source, and prints a short summary.

Exits 1 if an accuracy assertion has a ratio above 100 (a stale bound) or an error above
its bound (or not finite), or if there is nothing to report: the helpers fail such a test
already, so this is belt and braces for a record whose test did not fail.

    python3 tests/accuracy_report.py [DIR]    # DIR: default target/accuracy
"""

import math
import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STALE_RATIO = 100.0
EPS = sys.float_info.epsilon


def source_of(filename):
    """`pytest-123.tsv` -> pytest, `physics.tsv` -> cargo test physics."""
    stem = filename[: -len(".tsv")]
    return "pytest" if stem.startswith("pytest-") else f"cargo test {stem}"


def read(directory):
    """(rows, problems): rows as dicts; problems, lines that could not be read."""
    rows, problems = [], []
    for name in sorted(os.listdir(directory)):
        if not name.endswith(".tsv"):
            continue
        source = source_of(name)
        with open(os.path.join(directory, name), encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                fields = line.rstrip("\n").split("\t")
                try:
                    test, what, kind, achieved, bound = fields[:5]
                    achieved, bound = float(achieved), float(bound)
                    if kind not in ("accuracy", "plausible") or len(fields) != 6:
                        raise ValueError(kind)
                except ValueError:
                    problems.append(f"{name}:{n}: not a record: {line.strip()!r}")
                    continue
                # The ratio from the numbers, not the file's column.
                ratio = bound / max(achieved, EPS) if math.isfinite(achieved) else math.nan
                rows.append(dict(source=source, test=test, what=what, kind=kind,
                                 achieved=achieved, bound=bound, ratio=ratio))
    return rows, problems


def failures(rows):
    bad = []
    for r in rows:
        if r["kind"] != "accuracy":
            continue
        if not math.isfinite(r["achieved"]) or r["achieved"] > r["bound"]:
            bad.append((r, f"error {r['achieved']:.3e} above its bound {r['bound']:.1e}"))
        elif r["ratio"] > STALE_RATIO:
            bad.append((r, f"bound {r['bound']:.1e} is {r['ratio']:.0f}x the error {r['achieved']:.2e}"))
    return bad


def cell(text):
    return str(text).replace("|", "\\|")


def loosest_first(r):
    return (0 if math.isnan(r["ratio"]) else 1, -r["ratio"] if not math.isnan(r["ratio"]) else 0)


def markdown(rows, bad):
    accuracy = sorted((r for r in rows if r["kind"] == "accuracy"), key=loosest_first)
    plausible = [r for r in rows if r["kind"] == "plausible"]
    sources = sorted({r["source"] for r in rows})
    out = ["# Accuracy assertions: bound against the error achieved", "",
           "Written by `tests/accuracy_report.py` from `target/accuracy/*.tsv` (the run's "
           "recorded assertions). A bound more than 100x the error achieved is stale; "
           "plausibility checks are wide on purpose and exempt.", ""]
    if accuracy:
        top = accuracy[0]
        out.append(f"{len(accuracy)} accuracy assertions, {len(plausible)} plausibility checks; "
                   f"the largest bound/achieved ratio is {top['ratio']:.1f} "
                   f"({cell(top['test'])}: {cell(top['what'])}).")
    if bad:
        out += ["", f"**{len(bad)} failing:**", ""]
        out += [f"- {cell(r['test'])}: {cell(r['what'])}: {why}" for r, why in bad]
    out += ["", "## Per source", "", "| source | accuracy | plausible | largest ratio |", "|---|---|---|---|"]
    for s in sources:
        acc = [r["ratio"] for r in accuracy if r["source"] == s]
        n_pl = sum(1 for r in plausible if r["source"] == s)
        out.append(f"| {s} | {len(acc)} | {n_pl} | {max(acc):.1f} |" if acc else f"| {s} | 0 | {n_pl} | - |")
    out += ["", "## Accuracy assertions, the loosest first", "",
            "| test | what | achieved | bound | ratio |", "|---|---|---|---|---|"]
    out += [f"| {cell(r['test'])} | {cell(r['what'])} | {r['achieved']:.2e} | {r['bound']:.1e} | "
            f"{r['ratio']:.1f} |" for r in accuracy]
    out += ["", "## Plausibility checks (wide on purpose)", "",
            "| test | what | value | upper limit |", "|---|---|---|---|"]
    out += [f"| {cell(r['test'])} | {cell(r['what'])} | {r['achieved']:.3g} | {r['bound']:.3g} |"
            for r in plausible]
    return "\n".join(out) + "\n"


def main(argv):
    directory = argv[1] if len(argv) > 1 else os.path.join(REPO, "target", "accuracy")
    if not os.path.isdir(directory):
        print(f"accuracy report: no {directory}: run the tests first", file=sys.stderr)
        return 1
    rows, problems = read(directory)
    bad = failures(rows)
    path = os.path.join(directory, "report.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write(markdown(rows, bad))
    accuracy = [r for r in rows if r["kind"] == "accuracy"]
    n_plausible = len(rows) - len(accuracy)
    per_source = {}
    for r in accuracy:
        per_source[r["source"]] = per_source.get(r["source"], 0) + 1
    shown = os.path.relpath(path, REPO) if path.startswith(REPO + os.sep) else path
    print(f"accuracy report: {len(accuracy)} assertions, {n_plausible} plausibility checks -> {shown}")
    if per_source:
        print("  per source: " + ", ".join(f"{s} {n}" for s, n in sorted(per_source.items())))
    finite = [r for r in accuracy if not math.isnan(r["ratio"])]
    if finite:
        top = max(finite, key=lambda r: r["ratio"])
        print(f"  largest bound/achieved ratio {top['ratio']:.1f}: {top['test']}: {top['what']}")
    for p in problems:
        print(f"  {p}")
    for r, why in bad:
        print(f"  FAIL {r['test']}: {r['what']}: {why}")
    if not rows:
        print("  nothing recorded: the tests ran no accuracy assertion", file=sys.stderr)
    return 1 if bad or problems or not rows else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
