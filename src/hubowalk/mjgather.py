"""Many scattered values of one ``MjData``, read in one call.

MuJoCo keeps the arrays of an ``MjData`` (``qpos``, ``xpos``, ``sensordata``, ...) in one
buffer allocated with it, for its whole life (``mj_makeData`` carves every fixed-size array of
``mjData`` out of ``d->buffer``; the contacts and the stack live in the arena, not read here).
A per-tick reader that takes a few elements of each of several arrays pays per array a Python
call (a view, a ``tolist``); :class:`Gather` takes them all with one ``numpy.take`` from a
single view that spans those arrays (``numpy.lib.stride_tricks.as_strided`` on the lowest of
them, so that the view keeps ``d`` alive), with the flat indices computed once. The values
are the same doubles: a copy.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import as_strided


class GatherError(Exception):
    """The arrays are not float64 arrays of one buffer (a MuJoCo that lays them out
    otherwise)."""


class Gather:
    """``take()`` -> (n,) the elements ``(array, flat index)`` of ``spec`` in that order, from
    ``d``'s current state (a buffer of this object, overwritten by the next call); ``values()``
    -> the same as Python floats.

    ``spec``: ``(name, flat index)`` pairs, ``name`` an ``MjData`` array attribute (any shape,
    C-contiguous float64), the index into its flattened form."""

    def __init__(self, d, spec: Sequence[tuple[str, int]]) -> None:
        names = dict.fromkeys(n for n, _ in spec)
        arrays = {n: getattr(d, n) for n in names}
        for n, a in arrays.items():
            if a.dtype != np.float64 or not a.flags.c_contiguous:
                raise GatherError(f"MjData.{n} is not a C-contiguous float64 array")
        addr = {n: a.ctypes.data for n, a in arrays.items()}
        low = min(addr, key=addr.__getitem__)
        offset = {}
        for n, a in addr.items():
            off, rest = divmod(a - addr[low], 8)
            if rest:
                raise GatherError(f"MjData.{n} is not aligned with MjData.{low}")
            offset[n] = off
        idx = []
        for n, i in spec:
            if not 0 <= i < arrays[n].size:
                raise GatherError(f"index {i} outside MjData.{n} ({arrays[n].size})")
            idx.append(offset[n] + i)
        span = max(offset[n] + arrays[n].size for n in arrays)
        # (span,) one view over every array used, from the lowest: its base is that array,
        # whose base keeps ``d``'s memory alive
        self._view = as_strided(arrays[low], shape=(span,), strides=(8,), writeable=False)
        self._idx = np.array(idx, dtype=np.intp)
        self._out = np.empty(len(idx))
        self._take = self._view.take
        # a memoryview of the float64 buffer: its tolist() gives floats (typeshed says int),
        # a third cheaper than the array's
        self._as_list: Any = memoryview(self._out).tolist  # type: ignore[arg-type]  # an ndarray is a buffer (numpy's stubs lack __buffer__)

    def take(self) -> np.ndarray:
        """(n,) the values, this object's buffer."""
        return self._take(self._idx, out=self._out, mode="clip")

    def values(self) -> list[float]:
        """The values as Python floats."""
        self._take(self._idx, out=self._out, mode="clip")
        return self._as_list()
