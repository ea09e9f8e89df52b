#!/usr/bin/env python3
"""pdecore's stack on the Cortex-M targets, from GCC's per-function stack usage and call
graph (-fstack-usage -fcallgraph-info=su: a .ci file beside each object).

  stack.py [--check] [--quiet] BUILD_CROSS TARGET...

For every public pdecore function (declared in pdecore/include/pdecore/*.h, defined in
libpdecore) it finds the worst call chain on each target: the function's own frame plus
the deepest chain of callees, in bytes, and prints it with the chain. Calls into the
compiler's run-time library (__aeabi_*, memcpy, memset: no call graph of their own) are
counted as LIB_FRAME bytes each. The one indirect call site in pdecore is resolved by the
INDIRECT table below; an indirect call elsewhere is an error, and so is a frame GCC could
not bound (dynamic: alloca or a VLA). Recursion (a cycle in the call graph) is allowed
only as a function calling itself with a stated depth, a comment line just above its
definition saying "recursion depth <= N" (the multigrid cycles: one level per call);
its chain counts N of its frames. Any other cycle is an error.

Each public header states its bound in a line of its top comment,
    Stack bound: N bytes ...
and may give one function a bound of its own (a function far deeper than the rest),
    Stack bound of pde_NAME: N bytes ...
and --check fails (exit 1) when a function's worst chain on any target exceeds its bound
(its own, else the header's), or a header has no bound.
"""
import glob
import os
import re
import sys

LIB_FRAME = 64  # bytes allowed for one run-time library routine (leaf, a few pushes)

# indirect call sites: caller -> the functions it can reach through its pointer. stack.py
# fails on an indirect call not listed here (add the callbacks when a new one appears).
INDIRECT = {
    "pde_wound__walk": ["pdecore/src/wound_margin.c:lift_emit",
                        "pdecore/src/wound_metrics.c:margin_emit"],
}

HEADERS = "pdecore/include/pdecore"
NODE = re.compile(r'^node: \{ title: "([^"]+)" label: "([^"]*)"( shape : ellipse)? \}')
EDGE = re.compile(r'^edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
FRAME = re.compile(r'\\n(\d+) bytes \(([a-z,]+)\)')
BOUND = re.compile(r'Stack bound: (\d+) bytes')
BOUND_FN = re.compile(r'Stack bound of (pde_\w+): (\d+) bytes')
DEPTH = re.compile(r'recursion depth <= (\d+)')
WHERE = re.compile(r'\\n([^\\]+):(\d+):\d+')


def stated_depth(where):
    """The "recursion depth <= N" of the comment above a definition at FILE:LINE."""
    if where is None:
        return None
    path, line = where
    try:
        lines = open(path).read().split("\n")
    except OSError:
        return None
    for text in reversed(lines[max(0, line - 16):line - 1]):
        m = DEPTH.search(text)
        if m:
            return int(m.group(1))
        if text.strip() == "" or text.startswith("}"):
            break
    return None


def read_graph(objdir):
    frames, kinds, edges, ext, where = {}, {}, {}, set(), {}
    files = sorted(glob.glob(os.path.join(objdir, "*.ci")))
    if not files:
        sys.exit(f"stack.py: no .ci files in {objdir} (build with make cross)")
    for path in files:
        with open(path) as f:
            for line in f:
                m = NODE.match(line)
                if m:
                    title, label, ellipse = m.groups()
                    fm = FRAME.search(label)
                    if fm and not ellipse:
                        frames[title] = int(fm.group(1))
                        kinds[title] = fm.group(2)
                        wm = WHERE.search(label)
                        if wm:
                            where[title] = (wm.group(1), int(wm.group(2)))
                    else:
                        ext.add(title)
                    continue
                m = EDGE.match(line)
                if m:
                    edges.setdefault(m.group(1), set()).add(m.group(2))
    return frames, kinds, edges, ext - set(frames), where


def public_functions(frames):
    """name -> header for global functions declared in a public header and defined."""
    out, bounds, own = {}, {}, {}
    for h in sorted(glob.glob(os.path.join(HEADERS, "*.h"))):
        text = open(h).read()
        b = BOUND.search(text)
        bounds[os.path.basename(h)] = int(b.group(1)) if b else None
        for name, n in BOUND_FN.findall(text):
            own[name] = int(n)
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        code = re.sub(r"//[^\n]*", "", code)
        for name in re.findall(r"\b(pde_[A-Za-z0-9_]+)\s*\(", code):
            if name in frames and name not in out:
                out[name] = os.path.basename(h)
    return out, bounds, own


def analyse(objdir):
    frames, kinds, edges, ext, where = read_graph(objdir)
    errors = []
    for fn, kind in kinds.items():
        if kind != "static":
            errors.append(f"{fn}: stack frame is {kind} (alloca or a VLA)")
    for fn, callees in edges.items():
        if "__indirect_call" in callees:
            if fn not in INDIRECT:
                errors.append(f"{fn}: an indirect call stack.py does not know (add it to INDIRECT)")
                continue
            callees.discard("__indirect_call")
            for c in INDIRECT[fn]:
                if c not in frames:
                    errors.append(f"INDIRECT: {c} (called by {fn}) is not in the call graph")
                callees.add(c)
    memo, state, cycles = {}, {}, []

    def worst(fn, path):
        if fn in memo:
            return memo[fn]
        if fn not in frames:
            if fn in ext or fn.startswith("__aeabi_") or fn in ("memcpy", "memset", "memmove"):
                return (LIB_FRAME, [fn])
            errors.append(f"{fn}: called but not in the call graph")
            return (0, [fn])
        if state.get(fn) == "open":
            cycles.append(path[path.index(fn):] + [fn])
            return (0, [fn + " (recursion)"])
        state[fn] = "open"
        depth, name = 1, [fn]
        if fn in edges.get(fn, ()):
            depth = stated_depth(where.get(fn))
            if depth is None:
                errors.append(f"{fn} calls itself with no 'recursion depth <= N' above it")
                depth = 1
            name = [f"{fn} (x{depth})"]
        best = (0, [])
        for c in sorted(edges.get(fn, ())):
            if c == fn:
                continue
            r = worst(c, path + [fn])
            if r[0] > best[0]:
                best = r
        state[fn] = "done"
        memo[fn] = (depth * frames[fn] + best[0], name + best[1])
        return memo[fn]

    for fn in sorted(frames):
        worst(fn, [])
    for c in cycles:
        errors.append("recursion: " + " -> ".join(c))
    return frames, memo, errors


def short(fn):
    return fn.split(":")[-1]


def main(argv):
    check = "--check" in argv
    quiet = "--quiet" in argv
    args = [a for a in argv if not a.startswith("--")]
    if len(args) < 2:
        sys.exit(__doc__)
    cross, targets = args[0], args[1:]
    results, errors, frames0 = {}, [], None
    for t in targets:
        frames, memo, errs = analyse(os.path.join(cross, t, "obj"))
        results[t] = memo
        errors += [f"{t}: {e}" for e in errs]
        frames0 = frames0 or frames
    pub, bounds, own = public_functions(frames0)
    over = []
    if not quiet:
        print(f"pdecore stack: worst call chain of each public function, bytes "
              f"(run-time library routines at {LIB_FRAME} B each)")
        cols = "".join(f" {t:>13}" for t in targets)
        print(f"{'function':<40}{cols} {'bound':>6}  chain (on {targets[0]})")
    for h in sorted(set(pub.values())):
        if bounds.get(h) is None:
            errors.append(f"{h}: no 'Stack bound: N bytes' line")
    for fn in sorted(own):
        if fn not in pub:
            errors.append(f"a stack bound for {fn}, which is not a public function")
    for fn in sorted(pub, key=lambda f: (pub[f], f)):
        b = own.get(fn, bounds.get(pub[fn]))
        row = []
        for t in targets:
            n, chain = results[t].get(fn, (0, [fn]))
            row.append(n)
            if b is not None and n > b:
                over.append(f"{t}: {fn} needs {n} B, {pub[fn]} states {b} B")
        if not quiet:
            chain = " > ".join(short(c) for c in results[targets[0]].get(fn, (0, [fn]))[1])
            cols = "".join(f" {n:>13}" for n in row)
            print(f"{fn:<40}{cols} {b if b is not None else '-':>6}  {chain}")
    if not quiet:
        for h in sorted(bounds):
            worst = {t: max([results[t][f][0] for f in pub if pub[f] == h and f not in own] or [0])
                     for t in targets}
            print(f"  {h:<12} bound {bounds[h] if bounds[h] is not None else '-':>6} B; worst "
                  + ", ".join(f"{t} {worst[t]} B" for t in targets)
                  + "".join(f"; {f} bound {own[f]} B" for f in sorted(own) if pub.get(f) == h))
    for e in errors + over:
        print(f"stack: {e}", file=sys.stderr)
    if check and (errors or over):
        return 1
    if check:
        print(f"stack: {len(pub)} public functions within their headers' bounds on "
              + ", ".join(targets) + "; recursion only where its depth is stated; no dynamic frames")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
