"""CasADi functions called through their zero-copy buffers.

Calling a CasADi function from Python converts every argument to a ``DM`` and every
result back: about 50–100 µs per call whatever the function computes. The simulator
calls its integrator and its guard observation several times per event, and the
crank-angle engine has a dozen events per engine cycle, so that conversion used to cost
as much as the integration itself. :meth:`casadi.Function.buffer` evaluates on numpy
memory directly, for a few µs.

A base module (it imports nothing of ptctrl), so that the plant's crank-angle engine
(closed cycle and crank window per cylinder event) and the simulator share it.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

__all__ = ["BufferedFunction"]


class BufferedFunction:
    """``fn`` evaluated on numpy arrays through its buffer.

    Parameters
    ----------
    fn
        The CasADi function.
    inputs
        Names of the inputs passed, in call order (default: all, in ``fn``'s order); the
        others are left unset, i.e. zero.
    outputs
        Names of the outputs returned, in order (default: all).

    Notes
    -----
    One buffer per instance, so an instance must not be called re-entrantly (from inside
    its own evaluation) or from several threads at once. Each call returns fresh arrays.
    """

    def __init__(
        self,
        fn: ca.Function,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
    ) -> None:
        self.function = fn
        in_names = list(inputs) if inputs is not None else fn.name_in()
        out_names = list(outputs) if outputs is not None else fn.name_out()
        self._in = [(fn.index_in(n), fn.nnz_in(n), n) for n in in_names]
        for i, _, name in self._in:
            if not fn.sparsity_in(i).is_dense():
                raise ValueError(f"input '{name}' of {fn.name()} is sparse")
        self._out = []
        for name in out_names:
            j = fn.index_out(name)
            sp = fn.sparsity_out(j)
            # a structurally sparse output fills only its nonzeros: scatter them
            rows = None if sp.is_dense() else np.array(sp.find(), dtype=int)
            self._out.append((j, fn.nnz_out(j), sp.numel(), rows))
        self._buffer, self._eval = fn.buffer()
        self._keep: list[np.ndarray] = []

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluate on ``args`` (flat float arrays, one per input) -> flat output arrays.

        Raises
        ------
        ValueError
            If an argument has the wrong size.
        RuntimeError
            What the function raises (e.g. an integrator that fails).
        """
        if len(args) != len(self._in):
            raise ValueError(
                f"{self.function.name()} takes {len(self._in)} arguments, got {len(args)}"
            )
        keep = []
        for (i, nnz, name), value in zip(self._in, args, strict=True):
            a = np.ascontiguousarray(value, dtype=float).ravel()
            if a.size != nnz:
                raise ValueError(
                    f"argument '{name}' of {self.function.name()} has {a.size} values, "
                    f"expected {nnz}"
                )
            keep.append(a)
            self._buffer.set_arg(i, memoryview(a))  # type: ignore[arg-type]  # numpy stubs: __buffer__ on 3.12+
        results = []
        for j, nnz, _, _ in self._out:
            r = np.empty(nnz)
            results.append(r)
            self._buffer.set_res(j, memoryview(r))  # type: ignore[arg-type]  # numpy stubs: __buffer__ on 3.12+
        self._keep = keep  # the buffer points at these until the next call
        self._eval()
        out = []
        for (_, _, numel, rows), r in zip(self._out, results, strict=True):
            if rows is None:
                out.append(r)
            else:
                dense = np.zeros(numel)
                dense[rows] = r
                out.append(dense)
        return out
