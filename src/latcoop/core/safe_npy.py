"""Reading ``.npy`` files that may hold pickled objects, without running code from them.

``np.load(path, allow_pickle=True)`` unpickles whatever the file says: a crafted file runs any
code. V2X-Sim's preprocessed files are pickled dicts of arrays (coperception's ``np.save`` of a
dict), so latcoop reads them with an unpickler that builds only numpy arrays, dtypes and plain
Python containers and refuses every other class by name.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib import format as npy_format

# (module, name) an np.save-d object array of arrays, numbers and strings needs, under numpy 1 and 2
ALLOWED = {
    *((m, n) for m in ("numpy.core.multiarray", "numpy._core.multiarray") for n in ("_reconstruct", "scalar")),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
    *(("builtins", n) for n in ("dict", "list", "tuple", "set", "frozenset", "int", "float", "complex", "bool", "str", "bytes", "bytearray", "slice")),
    ("collections", "OrderedDict"),
}


class UnsafePickle(pickle.UnpicklingError):
    """A pickle that names a class latcoop does not build (it could run code)."""


class _Restricted(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in ALLOWED:
            return super().find_class(module, name)
        raise UnsafePickle(f"it asks to build {module}.{name}, which a file of arrays never needs (refused: it could run code)")


def load_npy(path: str | Path) -> Any:
    """The array of an ``.npy`` file; an object array is unpickled with only numpy arrays, dtypes and
    plain containers allowed (UnsafePickle otherwise). Raises what ``np.load`` raises for a file that
    is not ``.npy`` (ValueError, EOFError, OSError)."""
    with open(path, "rb") as handle:
        version = npy_format.read_magic(handle)
        read_header = npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0
        shape, fortran, dtype = read_header(handle)
        if not dtype.hasobject:
            handle.seek(0)
            return np.load(handle, allow_pickle=False)
        array = _Restricted(handle).load()
    if not isinstance(array, np.ndarray):
        raise ValueError(f"the pickled payload is a {type(array).__name__}, not the array its header announces")
    return array
