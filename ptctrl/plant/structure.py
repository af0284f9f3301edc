"""Structural analysis of square equation systems: matching and block-triangular order.

Pure graph algorithms on an incidence pattern (``rows`` = equations, ``cols`` =
unknowns); the assembler turns their findings into :class:`~ptctrl.errors.AssemblyError`
messages that name components.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["block_triangular_order", "match", "overdetermined_rows", "underdetermined_cols"]


def match(incidence: Sequence[Sequence[int]], n_cols: int) -> np.ndarray:
    """Maximum matching of rows to columns; ``result[row]`` is a column or -1."""
    # imported here: SciPy's sparse package is ~0.2 s of every import of ptctrl.plant
    # (e.g. `ptctrl params validate`), and only assembling a plant needs it
    import scipy.sparse as sp
    from scipy.sparse.csgraph import maximum_bipartite_matching

    n_rows = len(incidence)
    if n_rows == 0:
        return np.zeros(0, dtype=int)
    indptr = np.cumsum([0, *[len(r) for r in incidence]])
    indices = np.array([c for r in incidence for c in r], dtype=np.int32)
    graph = sp.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n_rows, n_cols))
    return maximum_bipartite_matching(graph, perm_type="column")


def overdetermined_rows(
    incidence: Sequence[Sequence[int]], row_match: np.ndarray, n_cols: int
) -> set[int]:
    """Rows reachable from unmatched rows by alternating paths (the over-determined part)."""
    col_to_row = -np.ones(n_cols, dtype=int)
    for r, c in enumerate(row_match):
        if c >= 0:
            col_to_row[c] = r
    frontier = [r for r, c in enumerate(row_match) if c < 0]
    seen = set(frontier)
    while frontier:
        r = frontier.pop()
        for c in incidence[r]:
            r2 = col_to_row[c]
            if r2 >= 0 and r2 not in seen:
                seen.add(int(r2))
                frontier.append(int(r2))
    return seen


def underdetermined_cols(
    incidence: Sequence[Sequence[int]], row_match: np.ndarray, n_cols: int
) -> set[int]:
    """Columns reachable from unmatched columns by alternating paths."""
    col_rows: list[list[int]] = [[] for _ in range(n_cols)]
    for r, cols in enumerate(incidence):
        for c in cols:
            col_rows[c].append(r)
    matched_cols = {int(c) for c in row_match if c >= 0}
    frontier = [c for c in range(n_cols) if c not in matched_cols]
    seen = set(frontier)
    while frontier:
        c = frontier.pop()
        for r in col_rows[c]:
            c2 = int(row_match[r])
            if c2 >= 0 and c2 not in seen:
                seen.add(c2)
                frontier.append(c2)
    return seen


def block_triangular_order(
    incidence: Sequence[Sequence[int]], row_match: np.ndarray
) -> list[list[int]]:
    """Strongly connected blocks of a perfectly matched system, in solving order.

    Returns a list of blocks, each a list of rows; solving the blocks in this order,
    every block needs only the unknowns of earlier blocks and its own (Tarjan's
    algorithm on the graph row -> rows whose matched unknown it uses).
    """
    n = len(incidence)
    col_to_row = {int(c): r for r, c in enumerate(row_match)}
    succ = [[col_to_row[c] for c in incidence[r] if col_to_row[c] != r] for r in range(n)]
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    stack: list[int] = []
    blocks: list[list[int]] = []
    counter = 0
    for root in range(n):
        if index[root] >= 0:
            continue
        work = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack[v] = True
            recurse = False
            for j in range(i, len(succ[v])):
                w = succ[v][j]
                if index[w] < 0:
                    work.append((v, j + 1))
                    work.append((w, 0))
                    recurse = True
                    break
                if on_stack[w]:
                    low[v] = min(low[v], index[w])
            if recurse:
                continue
            if low[v] == index[v]:
                block = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    block.append(w)
                    if w == v:
                        break
                blocks.append(sorted(block))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    # Tarjan emits a block only after every block it depends on: already solving order.
    return blocks
