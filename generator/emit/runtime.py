"""The fixed C: the interval runtime and the code that is the same for every architecture (no sympy).

`templates/runtime/` holds plain C files: the headers every module includes (`ivruntime.h`, the
interval primitives; `ivd_api.h`, the interface a module exports; `ivfixed.h`, the tables through which
generated code hands its programs to the fixed C) and the sources compiled once per toolchain and linked
into every module (`SOURCES`). Python loads a module in cffi's ABI mode from the declarations of
`ivd_api.h` (`cdef`), so no Python extension is compiled per module.
"""
from __future__ import annotations

import functools
import hashlib
from importlib import resources
from pathlib import Path

HEADERS = ("ivruntime.h", "ivd_api.h", "ivfixed.h", "ivcold.h", "ivcontract.h", "ivtape.h")
SOURCES = ("bookkeeping.c", "refine.c", "accuracy.c", "prims.c", "tape.c", "contract.c")


def folder() -> Path:
    """Where the fixed C lies (the include path of every compilation)."""
    return Path(str(resources.files("templates") / "runtime"))


@functools.lru_cache(maxsize=None)
def text(name: str) -> str:
    return (folder() / name).read_text()


@functools.lru_cache(maxsize=None)
def digest() -> str:
    """sha256 over every fixed file (names and bytes): part of every key of compiled code."""
    h = hashlib.sha256()
    for name in HEADERS + SOURCES:
        h.update(name.encode() + b"\0" + text(name).encode() + b"\0")
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def cdef() -> str:
    """The declarations cffi needs: ivd_api.h between its markers, without the visibility macro."""
    api = text("ivd_api.h")
    body = api.split("/* cdef begin */", 1)[1].split("/* cdef end */", 1)[0]
    return body.replace("IVD_EXPORT ", "")
