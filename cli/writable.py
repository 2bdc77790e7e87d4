"""Where a command writes, checked before any work; a .blend written whole or not at all.

A command that loads, segments and colorizes for a minute and then cannot
write its result has wasted the minute and says so in a traceback. So every
output path is checked first, each refusal naming it: its folder exists and
takes a new file, the file itself is not marked read-only (a rename would
replace it all the same), and the disk has room for a scene.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from pathlib import Path

from ..core.errors import ColorizerError

# A colorized scene's .blend (the sample room, textures referenced, not packed) is about 1 MiB: less free
# space than this cannot hold one.
MIN_FREE_BYTES = 2 * 2**20


def check_output_options(args, names=("save", "render")) -> None:
    """check_writable for each of the command's output options that is given (--save, --render)."""
    for name in names:
        path = getattr(args, name, None)
        if path is not None:
            check_writable(path, f"--{name}")


def check_writable(path, option: str) -> None:
    """Raise ColorizerError naming `path` (given as `option`) unless a file can be written there now."""
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        raise ColorizerError(f"{option} {path} is a folder, not a file")
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise ColorizerError(f"{option} {path}: the folder {folder} {what}")
    if path.exists() and not path.stat().st_mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH):
        raise ColorizerError(f"{option} {path} is read-only")
    check_folder(folder, f"{option} {path}: the folder {folder}")


def check_folder(folder, named: str) -> None:
    """Raise ColorizerError starting with `named` unless `folder` takes a new file and has room for a scene."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".fcol-write-test-")
        os.close(fd)
        os.remove(probe)
    except OSError as exc:
        raise ColorizerError(f"{named} is not writable ({exc.strerror or exc})") from None
    free = shutil.disk_usage(folder).free
    if free < MIN_FREE_BYTES:
        raise ColorizerError(f"{named} is on a disk with {free // 1024} KiB free, less than the "
                             f"{MIN_FREE_BYTES // 2**20} MiB a scene needs")


def write_whole(path, write) -> Path:
    """`write(partial)`, a hidden file beside `path` (in the same folder, so that a .blend's paths relative
    to its folder stay right), then renamed over `path`: `path` is the whole new file or what it was. On a
    failure the partial file (and Blender's own `partial@`) is removed and ColorizerError names `path`."""
    target = Path(path).resolve()
    partial = target.with_name(f".{target.stem}.partial{os.getpid()}{target.suffix}")
    try:
        write(partial)
        os.replace(partial, target)
    except (RuntimeError, OSError) as exc:
        for leftover in (partial, Path(f"{partial}@")):
            leftover.unlink(missing_ok=True)
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        raise ColorizerError(f"could not write {path}: {lines[-1] if lines else 'the write failed'}") from None
    return target


def save_blend(path) -> Path:
    """Save a copy of the open scene as `path`, whole or not at all (write_whole), read back before it
    replaces `path`: Blender reports success for a file its compressed writer could not finish (a disk
    that filled up, a file size limit), and a .blend whose end is missing does not read (its DNA block is
    written last)."""
    import bpy

    from .output import stdout_silenced

    def save_and_read_back(partial):
        with stdout_silenced():  # Blender's "Info: Saved copy as" would name the hidden partial file
            bpy.ops.wm.save_as_mainfile(filepath=str(partial), copy=True)
        with bpy.data.libraries.load(str(partial)) as _:
            pass

    return write_whole(path, save_and_read_back)
