"""Dependency graph of a system: stepping order and algebraic loops.

Nodes are variables ``(component, variable)`` (component names may hold dots after
flattening nested systems, ``sub.gain``). Edges are

- every connection, ``start -> end``;
- inside a component, ``input -> output`` when the output depends directly on that
  input (modelDescription ``ModelStructure/Outputs/Unknown@dependencies``; an output
  without the attribute depends on every input, FMI 2.0 section 2.2.8).

An algebraic loop is a cycle of this graph: a chain of direct feedthrough closed on
itself. Any non-feedthrough component (a state, a delay) on the cycle breaks it.

The Gauss-Seidel order (:func:`gauss_seidel_order`) is a topological order of the
components along the connections, sources first, so that each component reads the
newest values. Where the connections form a cycle (legal when a component on it has
no feedthrough), the cycle is cut at a component none of whose feedthrough sources is
pending: a component whose input is fed by an output with direct feedthrough always
comes after that output's component. Ties go to the declaration order. Components on
one algebraic loop form one group, stepped together and iterated by the master when
``loop="iterate"``; if the component-level feedthrough edges themselves form a cycle
that is no variable-level loop (possible with several outputs), the declaration order
decides there.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from orchestrator.config import Connection


def _has_feedthrough(model, output: str, inputs: Sequence[str] | None = None
                     ) -> tuple[str, ...]:
    """Inputs of ``model`` that ``output`` depends on directly (``inputs``: the model's
    inputs in order, when the caller has them)."""
    variable = model.variables.get(output)
    if variable is None or variable.causality != "output":
        return ()
    if inputs is None:
        inputs = [v.name for v in model.variables.values() if v.causality == "input"]
    if variable.dependencies is None:
        return tuple(inputs)
    known = set(inputs)
    return tuple(d for d in variable.dependencies if d in known)


Node = tuple[str, str]


def variable_graph(models: Mapping[str, object], connections: Iterable[Connection]
                   ) -> dict[Node, list[Node]]:
    """Directed graph of the system's variables.

    Parameters
    ----------
    models : mapping of str to ModelInfo
        Component name to its model (anything with ``variables`` whose values have
        ``name``, ``causality`` and ``dependencies``).
    connections : iterable of Connection

    Returns
    -------
    dict of (component, variable) to list of (component, variable)
        Adjacency lists, in a deterministic order.
    """
    graph: dict[Node, dict[Node, None]] = {}  # ordered sets: linear in the edges

    def add(a: Node, b: Node) -> None:
        graph.setdefault(a, {})[b] = None
        graph.setdefault(b, {})

    for name, model in models.items():
        inputs = [v.name for v in model.variables.values() if v.causality == "input"]
        for variable in model.variables.values():
            if variable.causality == "output":
                for source in _has_feedthrough(model, variable.name, inputs):
                    add((name, source), (name, variable.name))
    for connection in connections:
        add((connection.start.component, connection.start.variable),
            (connection.end.component, connection.end.variable))
    return {node: list(targets) for node, targets in graph.items()}


def strongly_connected_components(graph: Mapping) -> list[list]:
    """Tarjan's algorithm, iterative; components in reverse topological order.

    Parameters
    ----------
    graph : mapping of node to successors

    Returns
    -------
    list of list
        Each strongly connected component, nodes in discovery order.
    """
    index: dict = {}
    low: dict = {}
    on_stack: set = set()
    stack: list = []
    result: list[list] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph.get(root, ())))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, successors = work[-1]
            advanced = False
            for succ in successors:
                if succ not in index:
                    index[succ] = low[succ] = counter
                    counter += 1
                    stack.append(succ)
                    on_stack.add(succ)
                    work.append((succ, iter(graph.get(succ, ()))))
                    advanced = True
                    break
                if succ in on_stack:
                    low[node] = min(low[node], index[succ])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                result.append(component[::-1])
    return result


def _cycle_through(graph: Mapping, members: set, start: Node) -> list[Node]:
    """A simple cycle from ``start`` back to it inside ``members`` (breadth first, shortest)."""
    parents: dict = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for succ in graph.get(node, ()):
                if succ not in members:
                    continue
                if succ == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(parents[path[-1]])
                    return [*path[::-1], start]
                if succ not in parents:
                    parents[succ] = node
                    following.append(succ)
        frontier = following
    return [start, start]


def algebraic_loops(models: Mapping[str, object], connections: Iterable[Connection]
                    ) -> list[list[Node]]:
    """Every algebraic loop of the system, each as one closed cycle of variables.

    Parameters
    ----------
    models : mapping of str to ModelInfo
    connections : iterable of Connection

    Returns
    -------
    list of list of (component, variable)
        Per loop (strongly connected set of variables), one cycle
        ``[a.u, a.y, b.u, b.y, a.u]`` starting at its first declared variable; empty
        when there is none (:func:`format_loop` writes it).
    """
    graph = variable_graph(models, connections)
    order = {node: i for i, node in enumerate(graph)}
    loops = []
    for scc in strongly_connected_components(graph):
        if len(scc) == 1 and scc[0] not in graph[scc[0]]:
            continue
        first = min(scc, key=order.__getitem__)
        loops.append(_cycle_through(graph, set(scc), first))
    loops.sort(key=lambda cycle: order[cycle[0]])
    return loops


def format_loop(cycle: Sequence[Node]) -> str:
    """``'a.u -> a.y -> b.u -> b.y -> a.u'``."""
    return " -> ".join(f"{component}.{variable}" for component, variable in cycle)


def gauss_seidel_order(models: Mapping[str, object], connections: Sequence[Connection]
                       ) -> list[tuple[str, ...]]:
    """Order in which Gauss-Seidel steps the components (see the module docstring).

    Parameters
    ----------
    models : mapping of str to ModelInfo
        In declaration order.
    connections : sequence of Connection

    Returns
    -------
    list of tuple of str
        Groups of components; a group holds one component, or every component of one
        algebraic loop (in declaration order).
    """
    names = list(models)
    position = {name: i for i, name in enumerate(names)}
    group_of = {name: name for name in names}

    def find(name: str) -> str:
        while group_of[name] != name:
            group_of[name] = group_of[group_of[name]]
            name = group_of[name]
        return name

    graph = variable_graph(models, connections)
    for scc in strongly_connected_components(graph):
        if len(scc) == 1 and scc[0] not in graph[scc[0]]:
            continue
        comps = sorted({c for c, _ in scc if c in position}, key=position.__getitem__)
        for other in comps[1:]:
            root_a, root_b = find(comps[0]), find(other)
            if root_a != root_b:
                keep, drop = sorted((root_a, root_b), key=position.__getitem__)
                group_of[drop] = keep
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(find(name), []).append(name)

    preds_all: dict[str, set[str]] = {g: set() for g in groups}
    preds_must: dict[str, set[str]] = {g: set() for g in groups}
    inputs = {n: [v.name for v in m.variables.values() if v.causality == "input"]
              for n, m in models.items()}
    for connection in connections:
        a, b = connection.start.component, connection.end.component
        if a not in position or b not in position:
            continue
        ga, gb = find(a), find(b)
        if ga == gb:
            continue
        preds_all[gb].add(ga)
        if _has_feedthrough(models[a], connection.start.variable, inputs[a]):
            preds_must[gb].add(ga)

    remaining = sorted(groups, key=position.__getitem__)
    done: set[str] = set()
    order: list[tuple[str, ...]] = []
    while remaining:
        ready = [g for g in remaining if preds_all[g] <= done]
        if not ready:
            ready = [g for g in remaining if preds_must[g] <= done] or remaining
        chosen = ready[0]
        remaining.remove(chosen)
        done.add(chosen)
        order.append(tuple(groups[chosen]))
    return order
