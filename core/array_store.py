"""A folder of NPZ files by content key: what was computed once, kept across sessions.

    store = ArrayStore(folder)
    arrays = store.get(key)          # {name: array}, or None: never stored, or damaged
    store.put(key, {"a": array})     # atomic; a read-only folder only costs time

Keys are digests of everything the stored result depends on (its inputs and
the code that computes it), so an entry is either what computing it again
gives or is never found. np.load runs with allow_pickle=False: a hostile file
in the folder cannot execute code, and any file that fails to read is
recomputed, never trusted.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from pathlib import Path

import numpy as np


def code_digest(*modules) -> str:
    """A digest of the source of the modules a stored result comes from: editing one retires its entries."""
    digest = hashlib.blake2b(digest_size=8)
    for module in modules:
        digest.update(Path(module.__file__).read_bytes().replace(b"\r\n", b"\n"))
    return digest.hexdigest()


class ArrayStore:
    def __init__(self, folder: str | Path | None):
        self.folder = Path(folder) if folder else None

    def path(self, key: str) -> Path | None:
        return self.folder / f"{key}.npz" if self.folder else None

    def get(self, key: str) -> dict | None:
        path = self.path(key)
        if path is None or not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as arrays:
                return {k: arrays[k] for k in arrays.files}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None  # a damaged entry is recomputed, never trusted

    def put(self, key: str, arrays: dict) -> None:
        path = self.path(key)
        if path is None:
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            partial = path.with_name(f".{key}.{os.getpid()}.partial.npz")
            np.savez(partial, **arrays)
            partial.replace(path)
        except OSError:
            pass  # the store is an optimisation: a read-only folder only costs time
