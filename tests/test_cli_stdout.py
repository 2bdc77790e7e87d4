"""Each command's stdout, run as its own process, is its result alone: one JSON object with --json,
on success and on a refusal alike, whatever Blender logs (5.x logs to stdout from the moment bpy loads).

Run under every Blender `make test` and `make test-lts` cover, 5.2 included.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("bpy")

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "cli" / "run.py"
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
SOFA_IMAGE = "render-sh3d-blendswap-cc0-couch-v0"
BEDROOM = ROOT / "samples" / "scenes" / "bedroom" / "scene.json"

pytestmark = pytest.mark.blender


def run_py(*args, python=(sys.executable,), env=None, timeout=300):
    return subprocess.run([*python, str(RUN), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, env=env)


def commands(tmp: Path) -> dict:
    """Per command, the arguments of a run that succeeds and of one that is refused."""
    (tmp / "a-file").write_text("not a folder")
    return {
        "fcol_segment": ([SOFA, "--category", "sofa"], [tmp / "missing.obj", "--category", "sofa"]),
        "fcol_colorize": (["--model", SOFA, "--category", "sofa", "--image-object", SOFA_IMAGE,
                           "--save", tmp / "sofa.blend"],
                          ["--model", SOFA, "--category", "sofa", "--image-object", "no-such-object"]),
        "fcol_recommend": ([BEDROOM, "--theme", "ncp-001", "--samples", "1"],
                           [BEDROOM, "--theme", "#12345"]),
        "fcol_batch": ([BEDROOM, "--out", tmp / "batch", "--theme", "ncp-001"],
                       [BEDROOM, "--out", tmp / "a-file" / "batch", "--theme", "ncp-001"]),
        "fcol_list": (["themes"], ["--database", tmp / "no-database"]),
    }


@pytest.mark.parametrize("outcome", ["succeeds", "is refused"])
def test_json_stdout_is_one_object_for_every_command(tmp_path, outcome):
    for command, (good, bad) in commands(tmp_path).items():
        proc = run_py(command, *(good if outcome == "succeeds" else bad), "--json")
        assert proc.returncode == (0 if outcome == "succeeds" else 2), (command, proc.stderr[-3000:])
        result = json.loads(proc.stdout)  # the whole of stdout: nothing before or after the object
        assert isinstance(result, dict) and result["ok"] is (outcome == "succeeds"), (command, result)
        if outcome == "is refused":
            errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
            assert len(errors) == 1 and result["error"] in errors[0], (command, proc.stderr[-3000:])
        assert "Not freed memory" not in proc.stdout


def test_text_output_has_no_blender_lines_either(tmp_path):
    proc = run_py("fcol_segment", SOFA, "--category", "sofa")
    assert proc.returncode == 0, proc.stderr[-3000:]
    faces = proc.stdout.splitlines()
    assert faces and all(line.isidentifier() for line in faces), faces[:5]  # one role name per face
    proc = run_py("fcol_recommend", BEDROOM, "--theme", "ncp-001", "--samples", "1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.startswith("Recommended a scheme: 8 object(s)"), proc.stdout[:300]  # printed, then exit


def test_a_python_without_the_wheels_gets_one_error_line(tmp_path):
    """The checkout's run.py from a Python that has bpy's numpy but no scipy: one line that says what to do."""
    bare = tmp_path / "numpy-only"
    bare.mkdir()
    import numpy

    numpy_dir = Path(numpy.__file__).parent
    (bare / "numpy").symlink_to(numpy_dir)
    if (numpy_dir.parent / "numpy.libs").is_dir():
        (bare / "numpy.libs").symlink_to(numpy_dir.parent / "numpy.libs")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = str(bare)
    proc = run_py("fcol_segment", SOFA, "--category", "sofa", "--json", python=(sys.executable, "-S"), env=env)
    assert proc.returncode == 2, proc.stderr[-3000:]
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "lacks scipy, scikit-learn" in errors[0] and "blender -b -c" in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert json.loads(proc.stdout)["ok"] is False
