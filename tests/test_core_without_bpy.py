"""core must import and work where bpy cannot be imported at all."""

import json
import subprocess
import sys

from dev.paths import ROOT

# Run from the repository root, where `import dev` loads the package.
SCRIPT = """
import sys, importlib, pkgutil
sys.modules['bpy'] = None
sys.modules['mathutils'] = None
import dev
import furniture_colorizer.core as core
names = [m.name for m in pkgutil.iter_modules(core.__path__)]
for name in names:
    importlib.import_module('furniture_colorizer.core.' + name)
print(len(names))
"""


def test_core_imports_with_bpy_blocked():
    result = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert int(result.stdout.strip()) >= 5


# fcol_segment reads an OBJ with no Blender at all (the installed commands run it from a numpy-only Python).
SEGMENT = """
import json, sys
sys.modules['bpy'] = None
sys.modules['mathutils'] = None
import dev
from furniture_colorizer.cli import segment
args = segment.parser().parse_args(['samples/room/models/sofa2/sofa2.obj', '--category', 'sofa', '--json'])
out = segment.run(args)
print(json.dumps({'faces': len(out['faces']), 'labels': sorted(set(out['faces'])), 'up': out['orientation']['up']}))
"""


def test_fcol_segment_reads_an_obj_with_bpy_blocked():
    result = subprocess.run([sys.executable, "-c", SEGMENT], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["faces"] > 1000 and len(out["labels"]) >= 2 and out["up"] == "+y"
