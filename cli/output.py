"""What a command prints: clean JSON (or a few lines) on stdout, everything else on stderr.

Blender writes lines of its own to the C-level stdout: its log (CLOG, from
5.x: 'color_management | Using OCIO=...' as bpy loads), 'Loaded image from
...', 'Saved: ...' per render, 'Info: Saved copy as ...', the leak report at
exit. Any of them would break a JSON reader of the command's output. A
command run as a process (cli/run.py, `blender -b -c`) sends file descriptor 1
to stderr for its whole life, before bpy loads, and writes its result to a
copy of the real stdout it keeps (`keep_stdout_for_results`). A command called
inside a process that goes on (the tests, a script) sends fd 1 to stderr only
while its work runs, and prints the result once fd 1 is stdout again.
"""

from __future__ import annotations

import json
import os
import sys
from contextlib import contextmanager, nullcontext, redirect_stdout

# The process's real stdout, once keep_stdout_for_results has sent fd 1 to stderr; else None.
_results = None


def _flush_c_stdio() -> None:
    """Flush the C library's stdout buffer, which would otherwise empty itself into whatever fd 1 is later."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # Windows has no CDLL(None); its CRT flushes per line on a console
        pass


@contextmanager
def _stdout_to(fd: int):
    """Inside the `with`, whatever anyone writes to stdout (C or Python) goes to file descriptor `fd`."""
    sys.stdout.flush()
    sys.stderr.flush()
    _flush_c_stdio()
    saved = os.dup(1)
    os.dup2(fd, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)


def stdout_to_stderr():
    """Inside the `with`, whatever anyone writes to stdout (C or Python) goes to stderr."""
    return _stdout_to(2)


@contextmanager
def stdout_silenced():
    """Inside the `with`, whatever anyone writes to stdout is dropped (Blender's reports of a step whose
    failure raises anyway)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        with _stdout_to(devnull):
            yield
    finally:
        os.close(devnull)


def keep_stdout_for_results() -> None:
    """From now until the process ends, fd 1 is stderr; results go to a copy of the real stdout."""
    global _results
    if _results is not None:
        return
    sys.stdout.flush()
    _flush_c_stdio()
    _results = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)


@contextmanager
def results_to_stdout():
    """Inside the `with`, print() writes the command's own output to the real stdout."""
    if _results is None:
        yield
        return
    try:
        with redirect_stdout(_results):
            yield
    finally:
        _results.flush()  # the process may leave by os._exit, which flushes nothing


def _plain(value):
    """numpy scalars and arrays, paths and sets as JSON values."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    return str(value)


def to_json(data) -> str:
    return json.dumps(data, default=_plain, sort_keys=True)


def print_json(data) -> None:
    stream = _results if _results is not None else sys.stdout
    stream.write(to_json(data) + "\n")
    stream.flush()


def error(message) -> None:
    print(f"error: {message}", file=sys.stderr, flush=True)


def refuse(message, as_json: bool) -> int:
    """A refused request: one error line on stderr, and with --json the same as one JSON object on stdout."""
    error(message)
    if as_json:
        print_json({"ok": False, "error": str(message)})
    from .args import REFUSED

    return REFUSED


def refused_arguments(exc: SystemExit, argv) -> int:
    """The exit status of a command line the parser refused (its error line is printed) or answered (--help);
    a refusal with --json is also one JSON object."""
    from .args import REFUSED

    code = exc.code if isinstance(exc.code, int) else REFUSED
    if code and wants_json(argv):
        print_json({"ok": False, "error": getattr(exc, "message", "bad arguments")})
    return code


def wants_json(argv) -> bool:
    """Whether the command line asks for JSON, read before (or without) parsing it."""
    return "--json" in list(argv)


def run_command(parse, run, print_text, argv, *, quiet_blender: bool = True) -> int:
    """A command's life: parse argv (bad arguments: one error line, exit 2), run, print JSON or text.

    A ColorizerError is a request that cannot be served: one error line, exit 2.
    """
    from ..core.errors import ColorizerError
    from .args import FAILED, OK

    try:
        with results_to_stdout():  # --help
            args = parse(argv)
    except SystemExit as exc:
        return refused_arguments(exc, argv)
    try:
        with stdout_to_stderr() if quiet_blender else nullcontext():
            out = run(args)
    except ColorizerError as exc:
        return refuse(exc, args.json)
    except Exception as exc:  # a fault of ours: the traceback for a report, and still one JSON object
        import traceback

        traceback.print_exc(file=sys.stderr)
        if args.json:
            print_json({"ok": False, "error": f"internal error: {type(exc).__name__}: {exc}"})
        return FAILED
    if args.json:
        print_json({"ok": True, **out} if isinstance(out, dict) else out)
    else:
        with results_to_stdout():
            print_text(out)
    return OK

