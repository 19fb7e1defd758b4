"""A* search (Hart, Nilsson and Raphael, 1968) with lazy edge validation.

The graph is implicit: `successors(node)` yields the neighbours of a node
with the cost of the edge to each. Edges whose validity is expensive to
decide (a collision check of the motion between two configurations) are
checked only when the search pops the node they lead to, so the edges of
nodes the search never reaches cost nothing. With a consistent heuristic
the first valid pop of a node carries its optimal cost, as in plain A*.

Pure Python; no pydrake.
"""

import dataclasses
import heapq
import itertools
import time

from drake_imitation.errors import ImitationError


class NoPathError(ImitationError):
    """The search exhausted the graph without reaching a goal."""


class BudgetExceededError(ImitationError):
    """The search ran out of its time budget before reaching a goal."""


@dataclasses.dataclass
class SearchResult:
    """The cheapest path found by `astar`.

    Attributes:
        path: Nodes from the start to the goal, inclusive.
        cost: Sum of the edge costs along `path`.
        expanded: Nodes expanded (popped with a valid edge).
        rejected: Edges found invalid when popped.
    """

    path: list
    cost: float
    expanded: int
    rejected: int


def astar(
    start,
    successors,
    heuristic,
    is_goal,
    *,
    edge_valid=None,
    budget_s=None,
    on_expand=None,
):
    """The cheapest path from `start` to any goal node.

    Args:
        start: The start node (hashable).
        successors: node -> iterable of (neighbour, edge cost >= 0).
        heuristic: node -> a lower bound of the cost from the node to a
            goal (admissible; consistent for optimality without re-opening).
        is_goal: node -> bool.
        edge_valid: (node, neighbour) -> bool, checked lazily when the
            neighbour is popped; None: every edge is valid.
        budget_s: Wall-clock seconds the search may take (None: no limit).
        on_expand: Called with every expanded node (progress reports).

    Returns:
        A `SearchResult`.

    Raises:
        NoPathError: no goal is reachable.
        BudgetExceededError: the budget ran out first.
    """
    if budget_s is not None and not budget_s > 0:
        raise ImitationError(f"budget_s must be > 0, got {budget_s!r}")
    deadline = None if budget_s is None else time.perf_counter() + budget_s
    tie = itertools.count()
    # Entries: (f, tie-break, g, node, parent).
    frontier = [(heuristic(start), next(tie), 0.0, start, None)]
    parents, costs = {}, {}
    expanded = rejected = 0
    while frontier:
        if deadline is not None and time.perf_counter() > deadline:
            raise BudgetExceededError(
                f"no path found within the budget of {budget_s:g} s "
                f"({expanded} nodes expanded)"
            )
        _, _, g, node, parent = heapq.heappop(frontier)
        if node in parents:
            continue
        if (
            parent is not None
            and edge_valid is not None
            and not edge_valid(parent, node)
        ):
            rejected += 1
            continue
        parents[node], costs[node] = parent, g
        expanded += 1
        if on_expand is not None:
            on_expand(node)
        if is_goal(node):
            path = [node]
            while parents[path[-1]] is not None:
                path.append(parents[path[-1]])
            return SearchResult(
                path=path[::-1], cost=g, expanded=expanded, rejected=rejected
            )
        for neighbour, edge_cost in successors(node):
            if neighbour in parents:
                continue
            if edge_cost < 0:
                raise ImitationError(
                    f"edge {node!r} -> {neighbour!r} has negative cost "
                    f"{edge_cost!r}; A* needs costs >= 0"
                )
            g_next = g + edge_cost
            heapq.heappush(
                frontier,
                (
                    g_next + heuristic(neighbour),
                    next(tie),
                    g_next,
                    neighbour,
                    node,
                ),
            )
    raise NoPathError(
        f"no path: the search exhausted the graph ({expanded} nodes "
        f"expanded, {rejected} edges invalid)"
    )


__all__ = ["BudgetExceededError", "NoPathError", "SearchResult", "astar"]
