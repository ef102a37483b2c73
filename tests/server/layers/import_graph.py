#!/usr/bin/env python3
"""The import graph of pealab's C++: includes between the folders of core/, db/ and server/.

  import_graph.py [ROOT]          prints one edge per (from, to) folder with its include count
  import_graph.py --check [ROOT]  also fails (exit 1) on a cycle between folders, or on an
                                  include from server/http into the application (api, runs, db)
  --allow A,B                     a cycle through exactly the folders A and B is known (reported,
                                  not failed)

The build enforces each library's dependencies (server/CMakeLists.txt); this reads the tree,
so a reader can see the layers, and a cycle inside core/ (one library) is caught too.
"""
import collections
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
TRANSPORT_MAY_NOT_USE = {'server/api', 'server/runs', 'db', 'server/studies', 'server/stages'}


def folder_of(path):
    parts = path.split('/')
    return 'db' if parts[0] == 'db' else '/'.join(parts[:2])


def resolve(root, src, name):
    for base in (os.path.dirname(src), 'server', 'core', '.'):
        p = os.path.normpath(os.path.join(base, name))
        if os.path.exists(os.path.join(root, p)):
            return p
    return None


def edges(root):
    out = collections.Counter()
    for top in ('core', 'db', 'server'):
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            for f in files:
                if not f.endswith(('.cpp', '.hpp', '.h', '.in')):
                    continue
                rel = os.path.relpath(os.path.join(dirpath, f), root)
                if '/examples/' in rel or '/clients/' in rel or rel.count('/') < 1:
                    continue
                with open(os.path.join(root, rel), errors='replace') as fh:
                    text = fh.read()
                for name in INCLUDE.findall(text):
                    target = resolve(root, rel, name)
                    if target and folder_of(rel) != folder_of(target):
                        out[(folder_of(rel), folder_of(target))] += 1
    return out


def cycles(graph):
    succ = collections.defaultdict(set)
    for a, b in graph:
        succ[a].add(b)
    found, state = [], {}

    def visit(n, path):
        state[n] = 1
        for m in sorted(succ[n]):
            if state.get(m) == 1:
                found.append(path[path.index(m):] + [m])
            elif m not in state:
                visit(m, path + [m])
        state[n] = 2

    for n in sorted(succ):
        if n not in state:
            visit(n, [n])
    return found


def main(argv):
    check = '--check' in argv
    allowed = []
    args = []
    it = iter(argv)
    for a in it:
        if a == '--allow':
            allowed.append(set(next(it).split(',')))
        elif a != '--check':
            args.append(a)
    root = args[0] if args else os.path.join(os.path.dirname(__file__), '..', '..', '..')
    graph = edges(root)
    for (a, b), n in sorted(graph.items()):
        print(f'{a} -> {b}  {n}')
    print(f'# {len(graph)} edges between folders, {sum(graph.values())} includes across folders')
    if not check:
        return 0
    bad = []
    for c in cycles(graph):
        if set(c) in allowed:
            print('known cycle', ' -> '.join(c))
        else:
            bad.append(' -> '.join(c))
    bad += [f'{a} -> {b} (server/http is transport only)' for (a, b) in graph
            if a == 'server/http' and b in TRANSPORT_MAY_NOT_USE]
    for b in bad:
        print('FAIL', b)
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
