"""Every headless command the README shows runs as it is written, from the repository.

The README's examples name a user's own files (`sofa.obj`, `my_chair.jpg`): those run on a real file of
the same kind. What they write goes to a temporary folder instead of `out/` or `docs/images/`, and renders
are made small. The batch's two commands run in tests/test_batch.py, in the README's order.
"""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("bpy")

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "cli" / "run.py"
DATA = ROOT.parent / "shared" / "data"
# The user's files of the examples, as real files of the same kind.
STAND_INS = {
    "sofa.obj": ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj",
    "chair.obj": ROOT / "samples" / "room" / "models" / "modernArmchair" / "modernArmchair.obj",
    "chair.glb": DATA / "models" / "kenney_furniture_kit" / "loungeChair.glb",
    "my_chair.jpg": DATA / "photos" / "ikea" / "images" / "00000003_001.jpg",
    "room.json": ROOT / "samples" / "room" / "room.json",
    "scene.json": ROOT / "samples" / "scenes" / "bedroom" / "scene.json",
}
SMALL = {"--resolution": ["64", "48"], "--render-samples": ["1"]}
COMMAND = re.compile(r"(?:blender -b -c |cli/run\.py (?:-- )?)(fcol_\w+)((?: [^`]*)?)")

pytestmark = pytest.mark.blender


def readme_commands() -> list:
    """(command id, arguments) of every headless command in the README but the batch's."""
    found = []
    for line in (ROOT / "README.md").read_text().splitlines():
        for command, args in COMMAND.findall(line):
            if command != "fcol_batch":
                found.append((command, shlex.split(args)))
    return found


def runnable(args: list, tmp: Path) -> list:
    """The arguments with the user's files replaced by real ones and the outputs sent to `tmp`."""
    out = []
    for arg in args:
        if arg in STAND_INS:
            arg = str(STAND_INS[arg])
        elif arg.startswith(("out/", "docs/images/")):
            arg = str(tmp / Path(arg).name)
        out.append(arg)
    if "--render" in out:
        for option, value in SMALL.items():
            if option in out:
                at = out.index(option)
                out[at + 1:at + 1 + len(value)] = value
            else:
                out += [option, *value]
    return out


def test_the_readme_shows_every_command():
    assert {c for c, _ in readme_commands()} == {"fcol_colorize", "fcol_recommend", "fcol_segment", "fcol_list"}


@pytest.mark.parametrize("command, args", readme_commands(), ids=lambda v: v if isinstance(v, str) else None)
def test_a_readme_command_runs_as_written(command, args, tmp_path):
    argv = runnable(args, tmp_path)
    missing = [a for a in argv if a.endswith((".obj", ".glb", ".jpg", ".json")) and not Path(a).is_file()]
    if missing:
        pytest.skip(f"the shared data folder lacks {missing}")
    proc = subprocess.run([sys.executable, str(RUN), command, *argv], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip(), "a command prints its result"
    for option in ("--render", "--save"):
        if option in argv:
            assert Path(argv[argv.index(option) + 1]).is_file(), option
