"""The order in which gauss-seidel visits the FMUs, and the algebraic loops that no order resolves.

An FMU must be visited after every FMU whose direct-feedthrough output (one that depends on inputs at the
same time point, FMI 2.0's ModelStructure/Outputs) it takes. The FMUs of a cycle of such connections (a
strongly connected component of that graph) form an algebraic loop: they are visited together and
iterated at each exchange point until the values on the loop's connections settle (master.stepping).
"""
from typing import NamedTuple

from .errors import CosimError


class Stage(NamedTuple):
    """One visit of the exchange: a single FMU, or the members of an algebraic loop."""
    members: tuple      # instance names, in the system's order
    connections: tuple  # the loop's connections (source, dest) between its members; () for a single FMU

    @property
    def loop(self):
        return bool(self.connections)

    def describe(self):
        return f"{', '.join(self.members)} ({', '.join(f'{s} -> {d}' for s, d in self.connections)})"


def _components(instances, edges):
    """The strongly connected components of the graph (Tarjan's algorithm, iterative), each a set."""
    index, low, on_stack, stack, found, counter = {}, {}, set(), [], [], [0]
    for root in instances:
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root], key=instances.index)))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = set()
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.add(member)
                        if member == node:
                            break
                    found.append(component)
            elif child not in index:
                index[child] = low[child] = counter[0]
                counter[0] += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(edges[child], key=instances.index))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return found


def stages(instances, feeds, connections):
    """[Stage] in visiting order: a direct-feedthrough source before its destinations, ties in the system's
    order. feeds: {instance: {output: inputs it depends on directly}}; connections: [(source, dest)]."""
    instances = list(instances)
    edges = {name: set() for name in instances}
    feeding = []
    for source, dest in connections:
        (a, y), b = source.split(".", 1), dest.split(".", 1)[0]
        if feeds[a][y]:
            edges[a].add(b)
            feeding.append((source, dest))
    groups = {}
    for component in _components(instances, edges):
        for member in component:
            groups[member] = frozenset(component)
    after = {g: {groups[a] for a in instances for b in edges[a] if groups[b] == g and groups[a] != g}
             for g in set(groups.values())}
    order, done = [], set()
    while len(done) < len(after):
        ready = sorted((g for g in after if g not in done and after[g] <= done),
                       key=lambda g: min(instances.index(m) for m in g))
        if not ready:   # cannot happen for a condensation; a guard against a bug looping for ever
            raise CosimError("internal error: the feedthrough graph's components are not ordered")
        order += ready
        done.update(ready)
    result = []
    for g in order:
        members = tuple(m for m in instances if m in g)
        inside = tuple((s, d) for s, d in feeding if s.split(".", 1)[0] in g and d.split(".", 1)[0] in g)
        loop = len(members) > 1 or any(s.split(".", 1)[0] == d.split(".", 1)[0] for s, d in inside)
        # a loop iterates on all connections between its members, feeding or not: they carry its values
        result.append(Stage(members, tuple((s, d) for s, d in connections if s.split(".", 1)[0] in g
                                           and d.split(".", 1)[0] in g) if loop else ()))
    return result
