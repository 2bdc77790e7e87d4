"""The batch's results file: one JSON line per scene and scheme, appended by any number of processes.

Every append happens under an exclusive lock (cli/filelock.py), as one write
followed by fsync, so a killed writer leaves at most a truncated last line
(which readers skip and the next writer starts after). Under the same lock
the writer reads what others appended since it last looked, and records a
job key as done at most once: a second "ok" line for a key is never written,
whoever ran the job twice (a rerun racing a run that was not really dead).
The one exception is a render: a key done without one and run again with
--render gets one more "ok" line, the one with the render (and no more).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .filelock import FileLock

NAME = "results.jsonl"


def parse_lines(data: bytes) -> list:
    """The JSON objects among the lines; broken or truncated lines are skipped."""
    found = []
    for line in data.decode("utf-8", "replace").splitlines():
        try:
            value = json.loads(line)
        except ValueError:
            continue
        if isinstance(value, dict):
            found.append(value)
    return found


def _has_render(record: dict) -> bool:
    return record.get("status") == "ok" and bool((record.get("outputs") or {}).get("render"))


class ResultsFile:
    def __init__(self, folder, *, portable_lock: bool = False):
        self.path = Path(folder) / NAME
        self.lock_path = Path(folder) / (NAME + ".lock")
        self.portable_lock = portable_lock
        self._read_to = 0          # bytes of the file already parsed
        self._ok = set()
        self._rendered = set()     # keys with an "ok" line that has a render

    def lines(self) -> list:
        try:
            return parse_lines(self.path.read_bytes())
        except FileNotFoundError:
            return []

    def ok_keys(self, rendered: bool = False) -> set:
        """The keys recorded as done (re-read from the file); with `rendered`, those done with a render."""
        self._catch_up()
        return set(self._rendered if rendered else self._ok)

    def _adds_nothing(self, record: dict) -> bool:
        """An "ok" line for a key already done (with its render, or without one when this has none); a failed
        line always goes in, with its reason."""
        key = record.get("key")
        return record.get("status") == "ok" and (key in self._rendered or (key in self._ok and not _has_render(record)))

    def _catch_up(self) -> None:
        """Parse what was appended since the last look (only complete lines)."""
        try:
            with open(self.path, "rb") as f:
                f.seek(self._read_to)
                data = f.read()
        except FileNotFoundError:
            return
        end = data.rfind(b"\n") + 1
        done = [r for r in parse_lines(data[:end]) if r.get("status") == "ok"]
        self._ok |= {r.get("key") for r in done}
        self._rendered |= {r.get("key") for r in done if _has_render(r)}
        self._read_to += end

    def append(self, record: dict) -> bool:
        """Append one line unless its key is already done (with a render, if the line has one); True when written."""
        data = (json.dumps(record, sort_keys=True, default=str) + "\n").encode()
        with FileLock(self.lock_path, portable=self.portable_lock):
            self._catch_up()
            if self._adds_nothing(record):
                return False
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_BINARY", 0), 0o644)
            try:
                size = os.fstat(fd).st_size
                if size > self._read_to:  # a truncated last line (a killed writer): start on a fresh line
                    data = b"\n" + data
                os.write(fd, data)
                os.fsync(fd)
                self._read_to = size + len(data)
            finally:
                os.close(fd)
            if record.get("status") == "ok":
                self._ok.add(record.get("key"))
                if _has_render(record):
                    self._rendered.add(record.get("key"))
        return True
