# Two commands on a fresh machine: `make demo` and `make test`. Each sets up
# what it needs (an idempotent .venv on Python 3.11) first.
PYTHON311 ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SH3D := .cache/sh3d
UFOAI := .cache/ufoai
NEXUIZ := .cache/nexuiz
OPENARENA := .cache/openarena
BLENDER_EXT := $(VENV)/lib/python3.11/site-packages/bpy/5.0/scripts/addons_core/bl_pkg/cli/blender_ext.py
# The development code (dev/, not shipped) runs as modules from the repository root.
DEV := $(PY) -m dev
FETCH := dev/build

.PHONY: setup test demo bench textures sh3d ufoai nexuiz openarena database models segmentation eval-seg eval-colorize zip clean package

setup: $(STAMP)

$(STAMP): requirements.txt
	test -x $(PY) || $(PYTHON311) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	touch $(STAMP)

test: setup
	$(PY) -m pytest -q -m "not network"

# The tests that download on a clean machine (Debian packages, PyPI wheels) and those that need the
# full model library, which `make models` builds from Debian's Sweet Home 3D packages.
.PHONY: test-network
test-network: setup models
	$(PY) -m pytest -q -m "network or library"

demo: setup
	$(DEV).demo --out out/demo.png

# The warm timings, then the cold start and the growth to 300 objects in fresh processes
# (dev/bench_cold.py, dev/bench_scale.py).
bench: setup models
	$(DEV).bench --out reports/bench.json
	$(DEV).bench --cold --runs 7 --out reports/bench.json
	$(DEV).bench --scale --out reports/bench.json

# Rebuilds the texture library in database/textures from the real swatches.
sh3d:
	$(FETCH)/fetch_sweethome3d.sh $(SH3D)

ufoai:
	$(FETCH)/fetch_game_textures.sh ufoai-textures usr/share/games/ufoai/base/0textures.pk3 $(UFOAI)

nexuiz:
	$(FETCH)/fetch_game_textures.sh nexuiz-textures usr/share/games/nexuiz/data/textures.pk3 $(NEXUIZ)

openarena:
	$(FETCH)/fetch_game_textures.sh openarena-081-textures usr/share/games/openarena/baseoa/pak4-textures.pk3 $(OPENARENA)

textures: setup sh3d ufoai nexuiz openarena
	$(DEV).build.textures --sh3d $(SH3D) --ufoai $(UFOAI) --nexuiz $(NEXUIZ) --openarena $(OPENARENA) \
		--out database/textures --report reports/textures.json

# Rebuilds the image-model database (full build in .cache/fcol-database, the
# shipped one in database/) and writes reports/database.json.
database: setup sh3d
	$(DEV).build.database --sh3d $(SH3D)

# The labelled model library (.cache/fcol-database/models), from the Sweet Home
# 3D package; a rerun only redoes what changed.
models: setup sh3d
	$(DEV).build.model_library --sh3d $(SH3D)
	$(DEV).build.outside_models

# Trains the shipped segmentation classifiers (database/segmentation) on the
# training models.
segmentation: models
	$(DEV).train.segmentation --out database/segmentation --with none

# Trains on the training models, scores the held-out ones: reports/segmentation.{json,svg}.
eval-seg: models
	$(DEV).eval.segmentation --check-reproducible
	$(DEV).eval.orientation

# Glass found where the model file marks it transparent, with and without the file's materials read, and
# the cold cost of reading them: reports/evidence.json.
.PHONY: eval-evidence
eval-evidence: models
	$(DEV).eval.evidence

# Colorizes held-out models after reference images with the paper's method and three baselines, and IKEA photos
# by the aligned view beside area_layout, whole_object and flat_dominant: reports/colorize.json.
eval-colorize: models
	$(DEV).eval.colorize

# Fits the "Recommend scheme" model (database/scheme_model: the GMMs of the
# paper's section 5.2) on the bundled database, measures its pair term and sampler.
.PHONY: scheme-model
scheme-model: setup
	$(DEV).train.scheme_model --evaluate-sampler

# Recommend scheme (paper section 5.2): sampler vs exact optimum, the E_C ablation, time per scene in
# Blender: reports/recommend.json.
.PHONY: eval-recommend
eval-recommend: setup
	$(DEV).eval.recommend

# Rooms that follow the user's theme, measured on rendered pixels: the five sample scenes x 20 themes,
# no theme / the paper / Retexture by Theme / theme-adapted recommendation: reports/theme.json and
# reports/theme_sheet.png; run three times in fresh processes with empty caches (the third with another
# machine's float arithmetic), which `reproducible` and `other_machine` compare.
.PHONY: eval-theme
eval-theme: setup
	$(DEV).eval.theme --strengths 0.5,1.0 --check-reproducible

zip: setup
	mkdir -p dist
	$(PY) $(BLENDER_EXT) build --source-dir . --output-dir dist

# One extension zip per platform in dist/, with the wheels Blender lacks for Python 3.11 (Blender
# 4.5-5.0) and 3.13 (Blender 5.1+), cached in .cache/wheels.
package: setup
	$(DEV).release

clean:
	rm -rf out dist .pytest_cache

# The other Blender versions the manifest claims (4.5 LTS and 5.2 LTS; `make test` is
# 5.0): the whole suite in the latest bpy 4.5 LTS on PyPI in its own idempotent venv,
# and in bpy 5.2 LTS in a Debian 13 root (test-bpy52, below), each with requirements.txt's other pins and the numpy
# that Blender version ships; then the bpy-free core tests under numpy 2, which
# newer Blender ships, in a venv with only what the extension brings (scipy,
# scikit-learn, xatlas) and pytest: no bpy, so they also prove core needs none.
BPY_45 := 4.5.18
NUMPY_45 := 1.26.4
NUMPY_2 := 2.4.6
# pytest, ended with os._exit once Python's own exit handlers have run: the bpy
# module of Blender 4.5 can hang (and 4.2's segfaulted) in its C++ exit handlers,
# which run after Python has shut down, once an add-on's classes were registered.
LTS_PYTEST := -c 'import atexit, os, sys, pytest; code = pytest.main(["-q", "-p", "no:cacheprovider", *sys.argv[1:]]); \
	atexit._run_exitfuncs(); sys.stdout.flush(); sys.stderr.flush(); os._exit(int(code))'
# The core tests: the test modules of core that need neither Blender (bpy, bmesh,
# the bridge, app, operators, panels, cli's Blender commands) nor the build tools
# (dev's builds and evaluations, Pillow); found by what they import, wherever they live.
CORE_TESTS = $(shell grep -rl -E 'furniture_colorizer(\.core| as core)' --include='test_*.py' tests | sort | \
	xargs grep -L -E 'import bpy|importorskip..bpy|bmesh|mark\.blender|PIL|furniture_colorizer\.(bridge|app|operators|panels|cli)\b|dev\.(build|eval|train|release|bench|demo)\b')

.PHONY: test-lts test-bpy45 test-bpy52 test-np2

.venv-bpy%/.installed: requirements.txt
	test -x $(@D)/bin/python || $(PYTHON311) -m venv $(@D)
	$(@D)/bin/python -m pip install --quiet --upgrade pip
	grep -v -E '^(bpy|numpy)==' requirements.txt > $(@D)/requirements.txt
	$(@D)/bin/python -m pip install --quiet bpy==$(BPY_$*) numpy==$(NUMPY_$*) -r $(@D)/requirements.txt
	touch $@

.venv-np2/.installed: requirements.txt
	test -x $(@D)/bin/python || $(PYTHON311) -m venv $(@D)
	$(@D)/bin/python -m pip install --quiet --upgrade pip
	grep -E '^(scipy|scikit-learn|xatlas|pytest)==' requirements.txt > $(@D)/requirements.txt
	$(@D)/bin/python -m pip install --quiet numpy==$(NUMPY_2) -r $(@D)/requirements.txt
	touch $@

test-bpy45: .venv-bpy45/.installed
	.venv-bpy45/bin/python $(LTS_PYTEST)

# Blender 5.2 LTS runs Python 3.13, which this machine lacks: a Debian 13 root under .cache
# (debootstrap, Debian's python3.13) with bpy 5.2 and the numpy it accepts in a venv inside it;
# the suite runs there on this checkout (dev/debian13.sh binds the repository's parent at /src).
BPY_52 := 5.2.3
NUMPY_52 := 2.4.6
test-bpy52:
	dev/debian13.sh .cache/debian13 /opt/bpy52 $(BPY_52) $(NUMPY_52) -- python $(LTS_PYTEST)

test-np2: .venv-np2/.installed
	.venv-np2/bin/python $(LTS_PYTEST) -m 'not blender' $(CORE_TESTS)

# Runs all three and fails if any failed (4.2 LTS, out of support, is no longer claimed or run).
test-lts:
	status=0; \
	for target in test-bpy45 test-bpy52 test-np2; do $(MAKE) --no-print-directory $$target || status=1; done; \
	exit $$status

# Per-face labelling of single-piece meshes (core/face_labels.py) on the labelled PSB chairs and
# tables, 5-fold: one label / unary / graph cut accuracy by area, the graph cut's time: reports/psb.json.
.PHONY: eval-psb
eval-psb: setup
	$(DEV).eval.psb

# Trains the shipped per-face classifiers for single-piece meshes (database/face_labels) on the
# training models, every face labelled with its component's role.
.PHONY: face-labels
face-labels: models
	$(DEV).train.face_labels --out database/face_labels

# Held-out models made single-piece, labelled face by face, against one label; the dominant-share
# threshold; the graph cut's time; the library's real single-piece models: reports/single_piece.json.
.PHONY: eval-single-piece
eval-single-piece: models
	$(DEV).eval.single_piece

# docs/evaluation.md and the README's headline figures, from reports/*.json (tests/test_docs.py checks they agree).
.PHONY: report
report: setup
	$(DEV).report

# Every image the README shows, rebuilt from the shipped samples (small Cycles renders; the commands are the
# ones printed under the images).
DOCS_IMAGES := docs/images
# The pictures of docs/conventions.md, from the labelled libraries.
.PHONY: docs-conventions
docs-conventions: setup models
	$(DEV).build.convention_sheets --out $(DOCS_IMAGES)

.PHONY: docs-images
docs-images: setup
	$(DEV).demo --out $(DOCS_IMAGES)/demo.png --before
	$(DEV).demo --gallery --scenes living_room --out-dir $(DOCS_IMAGES)
	$(PY) cli/run.py fcol_colorize --model samples/room/models/sofa2/sofa2.obj --category sofa \
		--image-object render-sh3d-blendswap-cc0-couch-v0 --render $(DOCS_IMAGES)/colorize_sofa.png --before \
		--resolution 240 200
	$(PY) cli/run.py fcol_colorize --room samples/room/room.json --scene-record scene-ikea-00000321 \
		--render $(DOCS_IMAGES)/scene_by_example.png --before --resolution 360 240
