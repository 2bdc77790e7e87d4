"""Output faults, through the commands: fcol_colorize --save/--render and fcol_batch --out into a missing,
unwritable or full place, onto read-only files, and a disk that fills up during the write.

A place that cannot take the result is refused before any work (one `error:` line naming the path, exit
2, nothing written: no model was even read, so Blender printed nothing); a write that fails half-way
leaves no partial file and no "ok" result line.
"""

import os
import re
import resource
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import pytest

pytest.importorskip("bpy")

from scene_state import ROOT, SOFA_OBJ, files_state  # noqa: E402

pytestmark = pytest.mark.blender

RUN = ROOT / "cli" / "run.py"
BEDROOM = ROOT / "samples" / "scenes" / "bedroom" / "scene.json"


@pytest.fixture(scope="module")
def sofa_image():
    from scene_state import sofa_image

    return sofa_image().id


def _colorize(capfd, image, *extra):
    from furniture_colorizer import cli

    code = cli.HANDLERS["fcol_colorize"](["--model", str(SOFA_OBJ), "--category", "sofa", "--image-object", image,
                                          *map(str, extra)])
    out, err = capfd.readouterr()
    return code, out, err


def _batch(capfd, out_folder, *extra):
    from furniture_colorizer import cli

    code = cli.HANDLERS["fcol_batch"]([str(BEDROOM), "--theme", "ncp-001", "--out", str(out_folder),
                                       *map(str, extra)])
    out, err = capfd.readouterr()
    return code, out, err


# What Blender 5.2 logs while it imports a model, which can reach a captured stdout after the import's own
# command has ended (a command run as a process sends all of it to stderr: tests/test_cli_stdout.py).
BLENDER_LOG = re.compile(r"^(\d\d:\d\d\.\d+\s|OBJ import of '.*' took |[\d.]+ ms$)")  # the last: a line's end


def _refused(code, out, err, *named):
    assert code == 2, err
    ours = [line for line in out.splitlines() if not BLENDER_LOG.match(line)]
    assert ours == [] and len(err.splitlines()) == 1 and err.startswith("error: "), (out, err)
    assert all(str(n) in err for n in named), err


@contextmanager
def _tmpfs(folder, options):
    """A small tmpfs mounted on `folder` (a real read-only or full file system); skipped where mounting
    is not allowed."""
    folder.mkdir(exist_ok=True)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


@pytest.fixture
def read_only_folder(tmp_path):
    folder = tmp_path / "read-only"
    if os.geteuid() != 0:  # permissions stop anyone but root
        folder.mkdir()
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    with _tmpfs(folder, "ro,size=1m"):
        yield folder


@pytest.fixture
def full_disk(tmp_path):
    with _tmpfs(tmp_path / "full", "size=64k") as folder:
        yield folder


def _read_only_file(folder):
    path = folder / "sofa.blend"
    path.write_bytes(b"BLENDER: the user's earlier result")
    path.chmod(0o444)
    return path


# --- fcol_colorize ---------------------------------------------------------------------------------

@pytest.mark.parametrize("situation", ["missing folder", "parent is a file", "path is a folder",
                                       "read-only file", "render into a missing folder"])
def test_colorize_refuses_a_place_it_cannot_write_before_any_work(addon, capfd, tmp_path, sofa_image, situation):
    option, message = "--save", ""
    if situation == "missing folder":
        path, message = tmp_path / "nowhere" / "sofa.blend", "does not exist"
    elif situation == "parent is a file":
        (tmp_path / "notes.txt").write_text("a file")
        path, message = tmp_path / "notes.txt" / "sofa.blend", "is not a folder"
    elif situation == "path is a folder":
        path, message = tmp_path, "is a folder"
    elif situation == "read-only file":
        path, message = _read_only_file(tmp_path), "is read-only"
    else:
        option, path, message = "--render", tmp_path / "renders" / "sofa.png", "does not exist"
    before = files_state(tmp_path)
    _refused(*_colorize(capfd, sofa_image, option, path), path, message, option)
    assert files_state(tmp_path) == before


@pytest.mark.parametrize("situation", ["missing folder", "read-only file"])
def test_recommend_refuses_a_place_it_cannot_write_before_any_work(addon, capfd, tmp_path, situation):
    from furniture_colorizer import cli

    path = tmp_path / "nowhere" / "room.blend" if situation == "missing folder" else _read_only_file(tmp_path)
    before = files_state(tmp_path)
    code = cli.HANDLERS["fcol_recommend"]([str(BEDROOM), "--theme", "ncp-001", "--save", str(path)])
    _refused(code, *capfd.readouterr(), path)
    assert files_state(tmp_path) == before


def test_colorize_refuses_a_read_only_folder(addon, capfd, read_only_folder, sofa_image):
    path = read_only_folder / "sofa.blend"
    _refused(*_colorize(capfd, sofa_image, "--save", path), path, "not writable")
    assert files_state(read_only_folder) == {}


def test_colorize_refuses_a_full_disk(addon, capfd, full_disk, sofa_image):
    path = full_disk / "sofa.blend"
    _refused(*_colorize(capfd, sofa_image, "--save", path), path, "KiB free")
    assert files_state(full_disk) == {}


def test_colorize_replaces_a_writable_result_whole(addon, capfd, tmp_path, sofa_image):
    path = tmp_path / "sofa.blend"
    path.write_bytes(b"an earlier result")
    code, out, err = _colorize(capfd, sofa_image, "--save", path)
    assert code == 0, err
    assert path.read_bytes() != b"an earlier result" and path.stat().st_size > 10_000
    assert sorted(files_state(tmp_path)) == ["sofa.blend"]  # no temporary or backup file left beside it


def _with_file_size_limit(limit):
    """A child process that may write no file larger than `limit` bytes: a disk that fills up mid-write."""
    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return limited


def _run_limited(*args, limit):
    env = {**os.environ, "TMPDIR": os.environ.get("TMPDIR", "/tmp")}
    return subprocess.run([sys.executable, str(RUN), *map(str, args)], capture_output=True, text=True,
                          timeout=300, cwd=ROOT, env=env, preexec_fn=_with_file_size_limit(limit))


def test_a_save_that_fails_half_way_leaves_no_partial_file(tmp_path, sofa_image):
    path = tmp_path / "sofa.blend"
    proc = _run_limited("fcol_colorize", "--model", SOFA_OBJ, "--category", "sofa", "--image-object", sofa_image,
                        "--save", path, limit=8 * 1024)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines()[-1].startswith(f"error: could not write {path}"), proc.stderr[-2000:]
    assert files_state(tmp_path) == {}  # neither sofa.blend nor Blender's sofa.blend@


# --- fcol_batch ------------------------------------------------------------------------------------

def test_batch_refuses_an_out_that_is_a_file(addon, capfd, tmp_path):
    out = tmp_path / "results"
    out.write_text("not a folder")
    _refused(*_batch(capfd, out), out)
    assert out.read_text() == "not a folder"


def test_batch_refuses_a_read_only_out(addon, capfd, read_only_folder):
    _refused(*_batch(capfd, read_only_folder), read_only_folder, "not writable")
    assert files_state(read_only_folder) == {}


def test_batch_refuses_an_out_on_a_full_disk(addon, capfd, full_disk):
    _refused(*_batch(capfd, full_disk), full_disk, "KiB free")
    assert files_state(full_disk) == {}


def test_batch_refuses_a_read_only_results_file(addon, capfd, tmp_path):
    results = tmp_path / "results.jsonl"
    results.write_text('{"key": "x", "status": "ok"}\n')
    results.chmod(0o444)
    before = files_state(tmp_path)
    _refused(*_batch(capfd, tmp_path), results, "is read-only")
    assert files_state(tmp_path) == before


def test_a_batch_whose_disk_fills_up_leaves_no_partial_scene_and_no_ok_line(tmp_path):
    import json

    out = tmp_path / "out"
    proc = _run_limited("fcol_batch", BEDROOM, "--theme", "ncp-001", "--out", out, limit=256 * 1024)
    assert proc.returncode == 1, proc.stderr[-3000:]
    lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert [r["status"] for r in lines] == ["failed"], lines
    # Blender's own reason differs by version (5.0: "File too large"; 4.5: "No such file or directory")
    assert lines[0]["error"].startswith(f"could not write {out}"), lines
    assert "Traceback" not in proc.stderr
    assert sorted(files_state(out)) == ["results.jsonl", "results.jsonl.lock"]  # no .blend, whole or partial


def test_a_refused_colorize_writes_no_before_image_either(addon, capfd, tmp_path):
    render = tmp_path / "sofa.png"
    code, out, err = _colorize(capfd, "no-such-image-object", "--render", render, "--before",
                               "--resolution", "16", "16", "--render-samples", "1")
    assert code == 2 and "no-such-image-object" in err, err
    assert files_state(tmp_path) == {}  # neither the render nor the "before" rendered ahead of the action


def test_a_saved_blend_keeps_its_textures_paths_relative_to_its_own_folder(empty_scene, tmp_path):
    """The copy is written beside its target and renamed: a path relative to the .blend's folder (`//`)
    is remapped for the folder it is written in, which must be the one it ends up in."""
    import bpy
    import numpy as np
    from PIL import Image

    from furniture_colorizer.cli import writable

    (tmp_path / "tex").mkdir()
    texture = tmp_path / "tex" / "t.png"
    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(texture)
    image = bpy.data.images.load(str(texture))
    image.use_fake_user = True
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"))
    image.filepath = "//tex/t.png"
    name = image.name
    (tmp_path / "out").mkdir()
    saved = writable.save_blend(tmp_path / "out" / "copy.blend")
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["copy.blend"]  # no partial file left
    bpy.ops.wm.open_mainfile(filepath=str(saved))
    copied = bpy.data.images[name]
    assert copied.filepath.startswith("//")
    assert Path(bpy.path.abspath(copied.filepath)).resolve() == texture
