#!/usr/bin/env python3
"""Import cycles in the crate, between files and between top-level modules, and re-exports.

    python3 tests/check_imports.py [--verbose]

A file depends on another when its production code (everything outside `#[cfg(test)]`
items) names a path into it: a `use` declaration (groups expanded) or an inline path
(`crate::a::b::f()`, `super::x`, `self::y`, or `child::z` for a child module). A path resolves to the deepest module file
it names (`src/a/b.rs` or `src/a/b/mod.rs` for `crate::a::b`). A file's own
submodules declared with `mod` are not dependencies; re-exports (`pub use`) are.
Binaries (`src/bin/`) use the library only through `hopper_actuator::`, so they are
counted as their own files too.

Prints every cycle (each strongly connected component of more than one file, with the
edges inside it and the lines that make them) and exits 1 if there is any, between files
or between the top-level modules (`crate::a` for `src/a.rs` or `src/a/`). Also exits 1
on any re-export (`pub use`): every item has one import path, where it is defined.
"""

import argparse
import re
import sys
from collections import defaultdict
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"
CRATE = "hopper_actuator"

# Cycles known and not yet broken: each must stay exactly as listed (a new file in it, or
# a new cycle, fails; so does one that is gone, so that this list only shrinks). None
# today: a cycle found is a failure; one may be listed here, with its reason and what
# breaks it, only while it is being broken.
KNOWN_FILE_CYCLES = []


def module_of(path):
    """crate::a::b for src/a/b.rs or src/a/b/mod.rs; crate for lib.rs; bin::name for bins."""
    rel = path.relative_to(SRC).with_suffix("")
    parts = list(rel.parts)
    if parts[0] == "bin":
        return ("bin", *parts[1:])
    if parts[-1] in ("mod", "lib"):
        parts = parts[:-1]
    return ("crate", *parts)


def strip_comments_and_strings(text):
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    # String literals (not char literals or lifetimes): their contents are not paths.
    text = re.sub(r'r#*"(?:.|\n)*?"#*|"(?:\\.|[^"\\])*"', lambda m: '""' + "\n" * m.group(0).count("\n"), text)
    return text


def drop_cfg_test(text):
    """Removes items under #[cfg(test)] (a `mod tests { ... }` or one item), keeping lines."""
    out, i = [], 0
    for m in re.finditer(r"#\[cfg\(test\)\]", text):
        if m.start() < i:
            continue
        out.append(text[i:m.start()])
        j = m.end()
        # The item ends at its matching closing brace, or at a `;` before any brace.
        depth, k = 0, j
        while k < len(text):
            c = text[k]
            if c == ";" and depth == 0:
                k += 1
                break
            if c == "{":
                depth += 1
            elif c == "}":
                depth -= 1
                if depth == 0:
                    k += 1
                    break
            k += 1
        out.append("\n" * text[m.start():k].count("\n"))
        i = k
    out.append(text[i:])
    return "".join(out)


def expand_use(tree):
    """`a::{b, c::{d, e}}` -> [a::b, a::c::d, a::c::e] (as segment lists)."""
    tree = re.sub(r"\s+", "", tree)

    def parse(s, i):
        prefix, paths = [], []
        seg = ""
        while i < len(s):
            c = s[i]
            if s.startswith("::", i):
                if seg:
                    prefix.append(seg)
                seg = ""
                i += 2
                continue
            if c == "{":
                subs, i = parse_group(s, i + 1)
                for sub in subs:
                    paths.append(prefix + sub)
                return paths, i
            if c in ",}":
                break
            seg += c
            i += 1
        if seg:
            prefix.append(seg.split("as")[0] if re.fullmatch(r"\w+as\w+", seg) else seg)
        paths.append(prefix)
        return paths, i

    def parse_group(s, i):
        out = []
        while i < len(s) and s[i] != "}":
            paths, i = parse(s, i)
            out.extend(paths)
            if i < len(s) and s[i] == ",":
                i += 1
        return out, i + 1

    paths, _ = parse(tree, 0)
    return paths


def reexports(text):
    """(path segments, exported name) of every `pub use` (pub(crate) too)."""
    out = []
    for m in re.finditer(r"\bpub(?:\([^)]*\))?\s+use\s+([^;]+);", text):
        for p in expand_use(m.group(1)):
            alias = re.search(r"\bas\s+(\w+)\s*$", m.group(1)) if len(p) and "{" not in m.group(1) else None
            out.append((p, alias.group(1) if alias else p[-1]))
    return out


def references(text):
    """(line, path segments) of every path in production code, `pub use` re-exports apart
    (a façade is not a dependency of its file: a path through it is followed to the
    file that defines the item)."""
    refs = []
    for m in re.finditer(r"(\bpub(?:\([^)]*\))?\s+)?\buse\s+([^;]+);", text):
        if m.group(1):
            continue
        line = text.count("\n", 0, m.start()) + 1
        for p in expand_use(m.group(2)):
            refs.append((line, p))
    body = re.sub(r"\buse\s+[^;]+;", lambda m: "\n" * m.group(0).count("\n"), text)
    for m in re.finditer(r"(?<![\w:])(\w+(?:::\w+)+)", body):
        line = body.count("\n", 0, m.start()) + 1
        refs.append((line, m.group(1).split("::")))
    return refs


def resolve(segments, here, is_dir_module, modules, exports=None, depth=0):
    """The module file a path names, or None (std, a local item, the file itself). A name
    that a module re-exports resolves to the file the re-export names."""
    head, rest = segments[0], segments[1:]
    if head in ("crate", CRATE):
        base = ("crate",)
    elif head == "super":
        # super of a file's module; `super::super::` climbs further.
        base = here[:-1]
        while rest and rest[0] == "super":
            base, rest = base[:-1], rest[1:]
    elif head == "self":
        base = here
    elif (*here, head) in modules:
        # A path from a child module of this one (`use accumulator::Accumulator;` in
        # src/model/mod.rs).
        base, rest = (*here, head), rest
    else:
        return None
    if here[0] == "bin" and head != CRATE:
        return None
    best = None
    cur = base
    if cur in modules:
        best = cur
    for i, seg in enumerate(rest):
        nxt = (*cur, seg)
        if nxt in modules:
            cur = best = nxt
            continue
        if exports and depth < 8 and cur in exports and seg in exports[cur]:
            target_path, owner = exports[cur][seg]
            t = resolve(target_path, owner, False, modules, exports, depth + 1)
            if t is not None:
                return t
        break
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--verbose", action="store_true", help="list every file's dependencies")
    args = ap.parse_args()

    files = sorted(SRC.rglob("*.rs"))
    modules = {module_of(f): f for f in files}
    texts = {module_of(f): drop_cfg_test(strip_comments_and_strings(f.read_text())) for f in files}
    # module -> {exported name: (path, module the path is relative to)}
    exports = {m: {name: (p, m) for p, name in reexports(t)} for m, t in texts.items()}
    edges = defaultdict(dict)  # module -> {module: first line}
    n_facade = 0
    for f in files:
        here = module_of(f)
        is_dir = f.name in ("mod.rs", "lib.rs")
        # For src/a/mod.rs, `super::` is crate and `self::` is crate::a, as for src/a.rs.
        for line, segs in references(texts[here]):
            target = resolve(segs, here, is_dir, modules, exports)
            if target is None or target == here:
                continue
            if target != resolve(segs, here, is_dir, modules):
                n_facade += 1
            edges[here].setdefault(target, line)

    def name(m):
        return str(modules[m].relative_to(SRC.parent))

    def sccs(nodes, succ):
        index, low, stack, on, out = {}, {}, [], set(), []
        counter = [0]

        def visit(v):
            index[v] = low[v] = counter[0]
            counter[0] += 1
            stack.append(v)
            on.add(v)
            for w in succ.get(v, ()):
                if w not in index:
                    visit(w)
                    low[v] = min(low[v], low[w])
                elif w in on:
                    low[v] = min(low[v], index[w])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                out.append(comp)

        sys.setrecursionlimit(10000)
        for v in nodes:
            if v not in index:
                visit(v)
        return [c for c in out if len(c) > 1]

    if args.verbose:
        for m in sorted(edges):
            print(f"{name(m)} -> " + ", ".join(sorted(name(t) for t in edges[m])))

    failed = False
    file_cycles = sccs(sorted(modules), edges)
    known = [set(k) for k in KNOWN_FILE_CYCLES]
    for comp in file_cycles:
        members = set(comp)
        names = {name(m) for m in comp}
        if names in known:
            known.remove(names)
            print(f"known import cycle between {len(comp)} files (KNOWN_FILE_CYCLES):")
        else:
            failed = True
            print(f"import cycle between {len(comp)} files:")
        for m in sorted(comp):
            for t, line in sorted(edges[m].items()):
                if t in members:
                    print(f"  {name(m)}:{line} -> {name(t)}")

    for k in known:
        failed = True
        print(f"a known cycle is gone, remove it from KNOWN_FILE_CYCLES: {sorted(k)}")

    # Top-level modules: crate::a for everything under src/a (lib.rs itself is `crate`).
    def top(m):
        return m[:2] if m[0] == "crate" and len(m) > 1 else m

    top_edges = defaultdict(dict)
    for m, ts in edges.items():
        for t, line in ts.items():
            a, b = top(m), top(t)
            if a != b and b != ("crate",) and a != ("crate",):
                top_edges[a].setdefault(b, (m, line))
    tops = sorted({top(m) for m in modules})
    top_cycles = sccs(tops, top_edges)
    for comp in top_cycles:
        failed = True
        members = set(comp)
        print(f"import cycle between {len(comp)} top-level modules:")
        for a in sorted(comp):
            for b, (m, line) in sorted(top_edges[a].items()):
                if b in members:
                    print(f"  {'::'.join(a)} -> {'::'.join(b)} (first at {name(m)}:{line})")

    n_loose = sum(1 for f in files if f.parent == SRC)
    n_exports = sum(len(e) for e in exports.values())
    print(f"{len(files)} files, {sum(len(t) for t in edges.values())} file dependencies; "
          f"import cycles: {len(file_cycles)} between files, {len(top_cycles)} between top-level "
          f"modules; {n_loose} files loose in src/; {n_exports} re-exported names, "
          f"{n_facade} paths through one")
    # One import path per item: a `pub use` would give a second name.
    for m, names in sorted(exports.items()):
        for n in sorted(names):
            failed = True
            print(f"a re-export gives {n} a second path: {name(m)} (pub use); import it from where it is defined")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
