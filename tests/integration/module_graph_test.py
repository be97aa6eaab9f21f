#!/usr/bin/env python3
"""The module graph of docs/architecture.md §2 holds: every include of another module's
header ("module/...") and every CMake link to semap_<module> in server/<module>/ is an edge
the document allows, and the allowed graph has no cycle. Then the checker is shown to fail:
an edge the document forbids, added to the real ones, must be reported.

Usage: module_graph_test.py REPO_ROOT
"""
import pathlib
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s*"([a-z_]+)/')
LINK = re.compile(r'\bsemap_([a-z_]+)\b')


def allowed_graph(doc):
    block = re.search(r'```module-graph\n(.*?)```', doc, re.S)
    if not block:
        raise SystemExit('docs/architecture.md has no ```module-graph block')
    graph = {}
    for line in block.group(1).splitlines():
        if not line.strip():
            continue
        module, _, deps = line.partition('->')
        graph[module.strip()] = set(deps.split())
    return graph


def actual_edges(server, modules):
    """(from, to) -> first place it occurs, from includes and target_link_libraries."""
    edges = {}
    for module in modules:
        folder = server / module
        for path in sorted(folder.rglob('*')):
            if path.suffix in ('.h', '.cpp'):
                for number, line in enumerate(path.read_text(errors='replace').splitlines(), 1):
                    m = INCLUDE.match(line)
                    if m and m.group(1) in modules and m.group(1) != module:
                        edges.setdefault((module, m.group(1)), f'{path}:{number}')
            elif path.name == 'CMakeLists.txt':
                text = path.read_text()
                for call in re.finditer(r'target_link_libraries\((.*?)\)', text, re.S):
                    for dep in LINK.findall(call.group(1)):
                        if dep in modules and dep != module:
                            edges.setdefault((module, dep), f'{path} (target_link_libraries)')
    return edges


def violations(graph, edges):
    return [f'{a} -> {b} at {where}' for (a, b), where in sorted(edges.items())
            if b not in graph.get(a, set())]


def cycle(graph):
    state = {}

    def visit(node, path):
        state[node] = 'open'
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 'open':
                return path + [dep]
            if dep not in state:
                found = visit(dep, path + [dep])
                if found:
                    return found
        state[node] = 'done'
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node, [node])
            if found:
                return found
    return None


def main():
    root = pathlib.Path(sys.argv[1])
    graph = allowed_graph((root / 'docs' / 'architecture.md').read_text())
    server = root / 'server'
    modules = {p.name for p in server.iterdir() if (p / 'CMakeLists.txt').is_file()}
    failures = []
    undocumented = sorted(modules - graph.keys())
    if undocumented:
        failures.append(f'modules missing from the documented graph: {undocumented}')
    unknown = sorted(set().union(*graph.values(), graph.keys()) - modules)
    if unknown:
        failures.append(f'the documented graph names modules that do not exist: {unknown}')
    found = cycle(graph)
    if found:
        failures.append('the documented graph has a cycle: ' + ' -> '.join(found))
    edges = actual_edges(server, modules)
    failures += [f'forbidden edge {v}' for v in violations(graph, edges)]
    # The check must be able to fail: core may depend on nothing, so core -> slam is reported.
    probe = dict(edges)
    probe[('core', 'slam')] = 'server/core/probe.h:1 (injected by this test)'
    if not any(v.startswith('core -> slam') for v in violations(graph, probe)):
        failures.append('an injected forbidden edge core -> slam was not reported')
    if not cycle({**graph, 'core': graph['core'] | {'app'}}):
        failures.append('an injected cycle core -> app was not reported')
    for f in failures:
        print('FAIL:', f)
    print(f'{len(modules)} modules, {len(edges)} edges between them checked against '
          f'docs/architecture.md; {len(failures)} failures')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
