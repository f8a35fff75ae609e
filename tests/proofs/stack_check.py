#!/usr/bin/python3
"""Call-graph proof for the sbms core: no recursion, no dynamic stack, bounded worst case.

Reads the .ci files that gcc writes with -fcallgraph-info=su (one per object; VCG text:
a node per function with its frame size and whether it is static, an edge per call
site) and

  * fails if any function has a dynamic frame (alloca, VLA): "(dynamic...)" in its label;
  * fails if any call is indirect (gcc names the target __indirect_call), because the
    worst case of a call through a pointer cannot be bounded from the graph;
  * fails if the call graph has a cycle (direct or mutual recursion), printing it;
  * fails if a function calls something that is neither defined in the given files nor
    listed with --extern (the libm and compiler-support entry points the core may use);
  * computes, for every public function (name starting with --prefix, not static),
    worst(f) = frame(f) + max over callees g of worst(g), where an --extern callee
    counts --extern-frame bytes (its own frame is not in the graph; the allowance is a
    stated bound for the libm leaf routines, not a measurement);
  * fails if any public function's worst case exceeds --bound bytes.

Prints a table (text, or Markdown with --markdown) of frame, worst case and the deepest
path. Exit status: 0 iff every check passed; 1 if one failed; 2 on bad input.

Usage: stack_check.py [--bound BYTES] [--extern NAME,...] [--extern-file FILE]
                      [--extern-frame BYTES]
                      [--prefix sbms_] [--markdown] [--title TEXT] FILE.ci...
"""
import argparse
import re
import sys

NODE_RE = re.compile(r'^node:\s*\{\s*title:\s*"([^"]*)"\s*label:\s*"([^"]*)"(.*)\}\s*$')
EDGE_RE = re.compile(r'^edge:\s*\{\s*sourcename:\s*"([^"]*)"\s*targetname:\s*"([^"]*)"')
FRAME_RE = re.compile(r'(\d+) bytes \(([^)]*)\)')


def parse_ci(paths):
    """Returns (frames, qualifiers, edges, where): frames[title] = bytes for defined
    functions, qualifiers[title] = 'static' / 'dynamic' / ..., edges[title] = set of
    callee titles, where[title] = 'file:line' of the definition."""
    frames, quals, edges, where = {}, {}, {}, {}
    for path in paths:
        with open(path, encoding='utf-8') as f:
            for line in f:
                line = line.strip()
                m = NODE_RE.match(line)
                if m:
                    title, label, rest = m.groups()
                    fm = FRAME_RE.search(label)
                    # a node with a frame size is a definition; one without (drawn as an
                    # ellipse) is a function this file calls but does not define
                    if fm and 'ellipse' not in rest:
                        frames[title] = int(fm.group(1))
                        quals[title] = fm.group(2)
                        parts = label.split('\\n')
                        where[title] = parts[1] if len(parts) > 1 else path
                        edges.setdefault(title, set())
                    continue
                m = EDGE_RE.match(line)
                if m:
                    src, dst = m.groups()
                    edges.setdefault(src, set()).add(dst)
    return frames, quals, edges, where


def display(title):
    """A static function's title is 'path:name'; show 'name' (path)."""
    return title.rsplit(':', 1)[-1]


def find_cycle(edges, frames):
    """Returns one cycle (a list of titles) of the graph restricted to defined
    functions, or None. Iterative depth-first search with three colours."""
    white, grey, black = 0, 1, 2
    colour = {t: white for t in frames}
    for root in sorted(frames):
        if colour[root] != white:
            continue
        stack = [(root, iter(sorted(edges.get(root, ()))))]
        path = [root]
        colour[root] = grey
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                colour[node] = black
                stack.pop()
                path.pop()
                continue
            if nxt not in frames:
                continue
            if colour[nxt] == grey:
                return path[path.index(nxt):] + [nxt]
            if colour[nxt] == white:
                colour[nxt] = grey
                stack.append((nxt, iter(sorted(edges.get(nxt, ())))))
                path.append(nxt)
    return None


def worst_case(frames, edges, externs, extern_frame):
    """worst[t] = (bytes, path) for every defined function of an acyclic graph."""
    memo = {}

    def visit(t):
        # the graph is acyclic (checked before), so plain recursion terminates; its
        # depth is the longest call chain, far below Python's limit
        if t in memo:
            return memo[t]
        best, best_path = 0, []
        for g in sorted(edges.get(t, ())):
            if g in frames:
                w, p = visit(g)
            elif g in externs:
                w, p = extern_frame, [f'{g} (+{extern_frame})']
            else:
                continue
            if w > best:
                best, best_path = w, p
        memo[t] = (frames[t] + best, [display(t)] + best_path)
        return memo[t]

    for t in frames:
        visit(t)
    return memo


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('files', nargs='+', help='.ci files from gcc -fcallgraph-info=su')
    ap.add_argument('--bound', type=int, default=4096, help='bytes per public function')
    ap.add_argument('--extern', default='', help='comma-separated callees allowed outside the files')
    ap.add_argument('--extern-file', help="file of such callees, one a line, '#' comments")
    ap.add_argument('--extern-frame', type=int, default=256,
                    help='bytes charged for a call to an --extern function')
    ap.add_argument('--prefix', default='sbms_', help='prefix of the public functions')
    ap.add_argument('--markdown', action='store_true', help='print a Markdown table')
    ap.add_argument('--title', default='', help='heading printed above the table')
    args = ap.parse_args()

    try:
        frames, quals, edges, where = parse_ci(args.files)
    except OSError as e:
        print(f'stack_check: {e}', file=sys.stderr)
        return 2
    if not frames:
        print('stack_check: no function definitions found in the .ci files', file=sys.stderr)
        return 2
    externs = {x for x in args.extern.split(',') if x}
    if args.extern_file:
        with open(args.extern_file, encoding='utf-8') as f:
            externs |= {ln.split('#', 1)[0].strip() for ln in f} - {''}
    failures = []

    for t, q in sorted(quals.items()):
        if q != 'static':
            failures.append(f'{display(t)} ({where[t]}): stack frame is {q}, not static')
    for t, callees in sorted(edges.items()):
        for g in sorted(callees):
            if g == '__indirect_call':
                failures.append(f'{display(t)}: indirect call (cannot be bounded)')
            elif g not in frames and g not in externs:
                failures.append(f'{display(t)}: calls {g}, which is neither defined here '
                                f'nor an allowed extern')
    cycle = find_cycle(edges, frames)
    if cycle:
        failures.append('recursion: ' + ' -> '.join(display(t) for t in cycle))
        for f in failures:
            print(f'stack_check: FAIL: {f}', file=sys.stderr)
        return 1

    worst = worst_case(frames, edges, externs, args.extern_frame)
    public = sorted(t for t in frames if ':' not in t and t.startswith(args.prefix))
    rows = []
    for t in public:
        w, path = worst[t]
        rows.append((t, frames[t], w, path))
        if w > args.bound:
            failures.append(f'{t}: worst-case stack {w} bytes > bound {args.bound}')

    if args.title:
        print(f'### {args.title}\n' if args.markdown else f'== {args.title}')
    if args.markdown:
        print('| function | own frame (B) | worst case (B) | deepest path |')
        print('| --- | ---: | ---: | --- |')
        for t, own, w, path in rows:
            print(f'| `{t}` | {own} | {w} | {" → ".join(path)} |')
    else:
        width = max(len(t) for t, *_ in rows)
        print(f'{"function":<{width}}  {"own":>6}  {"worst":>6}  deepest path')
        for t, own, w, path in rows:
            print(f'{t:<{width}}  {own:>6}  {w:>6}  {" > ".join(path)}')
    mx = max(rows, key=lambda r: r[2])
    print(f'{"" if not args.markdown else chr(10)}'
          f'{len(frames)} functions, {sum(len(e) for e in edges.values())} call edges, '
          f'no recursion, no dynamic frames; largest worst case {mx[2]} bytes ({mx[0]}), '
          f'bound {args.bound} bytes; a call to an allowed external routine (libm, mem*) '
          f'counts {args.extern_frame} bytes')
    if failures:
        for f in failures:
            print(f'stack_check: FAIL: {f}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
