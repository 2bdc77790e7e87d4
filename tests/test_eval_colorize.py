"""dev/eval/colorize.py on one small held-out model and one reference, with tiny renders.

The held-out models come from the tests' library (tests/fixtures/library, committed).
"""

import math

import numpy as np
import pytest
from PIL import Image

from dev import paths

bpy = pytest.importorskip("bpy")

MODELS = paths.TEST_LIBRARY

from dev.eval import colorize as ev  # noqa: E402

pytestmark = pytest.mark.blender

RESOLUTION = 64
SAMPLES = 4


@pytest.fixture(scope="module")
def scene(addon, tmp_path_factory):
    from furniture_colorizer.bridge import colorization, library

    references = ev.training_references(colorization.get_database())
    records = [r for r in ev.held_out_models(MODELS) if references.get(r["category"])]
    assert records, "the tests' library has a held-out model of a category with training references"
    record = min(records, key=lambda r: (r["n_triangles"], r["id"]))
    obj = ev.build_scene(bpy, ev.load_model(MODELS, record), record["category"], RESOLUTION, SAMPLES)
    workdir = tmp_path_factory.mktemp("eval-colorize")
    lib = library.get_library()
    # The first reference (of a few, seeded) whose segmentation shows two parts: a real test of the masks.
    for reference in ev.pick_references(references[record["category"]], 4, np.random.default_rng(0)):
        case = ev.evaluate_case(bpy, obj, record["category"], reference, lib, seed=0, workdir=workdir,
                                case_key=record["id"])
        if case["parts_decoded"] >= 2:
            break
    yield {"record": record, "obj": obj, "reference": reference, "case": case, "workdir": workdir, "library": lib}
    bpy.ops.wm.read_factory_settings(use_empty=True)


def test_every_method_gives_a_finite_distance(scene):
    case = scene["case"]
    assert set(case["methods"]) == set(ev.METHODS)
    for method, result in case["methods"].items():
        assert math.isfinite(result["distance"]) and result["distance"] >= 0, method
        assert math.isfinite(result["weighted"]), method
        assert math.isfinite(result["symmetric"]) and result["symmetric"] >= 0, method
        assert len(result["part_distances"]) == case["visible_parts"]


def test_label_mask_decodes_to_the_segmented_parts(scene):
    from furniture_colorizer.bridge import colorization

    case = scene["case"]
    plan = colorization.plan_object(scene["obj"], scene["record"]["category"], scene["reference"],
                                library=scene["library"], seed=0)
    labels, invalid = ev.render_labels(bpy, scene["obj"], plan.polygon_part, len(plan.plans), scene["workdir"])
    assert invalid == 0 and case["undecodable_pixels"] == 0
    decoded = set(np.unique(labels[labels >= 0]).tolist())
    segmented = set(np.unique(plan.component_part).tolist())
    assert decoded <= segmented  # no pixel decodes to a part no polygon has
    assert len(decoded) == case["parts_decoded"] >= 2
    assert labels.shape == (RESOLUTION, RESOLUTION)


def test_part_palettes_come_from_the_masked_pixels(scene):
    """Use the label pass itself as the beauty image: each part's palette is its flat label colour."""
    from furniture_colorizer.bridge import colorization

    plan = colorization.plan_object(scene["obj"], scene["record"]["category"], scene["reference"],
                                library=scene["library"], seed=0)
    labels, _ = ev.render_labels(bpy, scene["obj"], plan.polygon_part, len(plan.plans), scene["workdir"])
    flat = np.asarray(Image.open(scene["workdir"] / "labels.png").convert("RGB"), dtype=np.float64) / 255.0
    parts = sorted(set(np.unique(labels[labels >= 0]).tolist()))
    for k, palette in zip(parts, ev.part_palettes(flat, labels, parts)):
        expected = ev.ro.LABEL_COLOURS[k] / 255.0
        assert np.abs(palette.colors - expected).max() < 1e-6, k
        assert ev.part_distances([np.tile(expected, (5, 1))], [palette])[0] < 1e-6


def test_derangement_moves_every_part():
    rng = np.random.default_rng(0)
    for n in range(2, 7):
        for _ in range(20):
            perm = ev.derangement(n, rng)
            assert sorted(perm.tolist()) == list(range(n)) and not np.any(perm == np.arange(n))
    assert ev.derangement(1, rng).tolist() == [0]


def test_summary_margins_are_baseline_minus_paper():
    values = {"paper": 10.0, "whole_object": 20.0, "flat_dominant": 15.0, "random_swatch": 30.0,
              "random_correspondence": 10.0}
    cases = [{"category": "chair", "methods": {m: {"distance": values[m] + (i if m != "random_swatch" else 0),
                                                   "weighted": values[m], "symmetric": values[m] + 2 * i}
                                               for m in ev.METHODS}}
             for i in range(3)]
    summary = ev.summarise(cases)
    assert summary["paper"]["mean_palette_distance"] == 11.0
    assert summary["paper"]["mean_symmetric_distance"] == 12.0
    assert summary["whole_object"]["paper_margin"]["absolute"] == 10.0
    assert summary["flat_dominant"]["paper_margin_symmetric"]["absolute"] == 5.0
    assert summary["random_swatch"]["paper_margin"]["relative"] == round(19.0 / 30.0, 4)
    assert summary["random_correspondence"]["paper_margin"]["paper_better_share"] == 0.0


def test_symmetric_distance_counts_colours_the_render_adds():
    from furniture_colorizer.core.palette import Palette

    reference = np.tile([0.8, 0.1, 0.1], (5, 1))
    rendered = np.array([[0.8, 0.1, 0.1]] * 4 + [[0.1, 0.1, 0.9]])  # one bin the reference lacks
    palette = Palette(rendered, np.full(5, 0.2))
    one_way = ev.part_distances([reference], [palette])[0]
    both = ev.part_symmetric([reference], [palette])[0]
    assert one_way < 1e-6 < both


def test_whole_object_measure_compares_the_photo_palette_with_every_solid_render_pixel():
    from furniture_colorizer.core.palette import Palette

    red, blue = [0.8, 0.1, 0.1], [0.1, 0.1, 0.9]
    photo = Palette(np.array([red] * 5), np.full(5, 0.2))
    rgba = np.zeros((40, 40, 4), dtype=np.uint8)  # transparent film: background pixels have alpha 0
    rgba[5:35, 5:35] = (*np.round(np.array(red) * 255), 255)
    same = ev.whole_object_distances(photo, rgba, seed=0)
    assert same["render_pixels"] == 900 and same["symmetric"] < 3.0  # 8-bit rounding, summed over five colours
    rgba[5:15, 5:35, :3] = np.round(np.array(blue) * 255)  # a third of the object in a colour the photo lacks
    other = ev.whole_object_distances(photo, rgba, seed=0)
    assert other["symmetric"] > same["symmetric"] + 20
    rgba[..., 3] = 0
    assert ev.whole_object_distances(photo, rgba, seed=0) == {}  # nothing rendered: not scored


def test_photo_summary_reads_the_measure_it_is_given():
    cases = [{"methods": {m: {"distance": 50.0, "symmetric": 40.0 + i} for m in ev.PHOTO_METHODS},
              "whole_object_measure": {m: {"distance": 30.0, "symmetric": 20.0 + (m == "aligned") * 10 + i}
                                       for m in ev.PHOTO_METHODS}} for i in range(4)]
    per_part = ev.summarise_photos(cases)
    whole = ev.summarise_photos(cases, measure="whole_object_measure")
    assert per_part["aligned"]["mean_symmetric_distance"] == 41.5
    assert whole["aligned"]["mean_symmetric_distance"] == 31.5 and whole["flat_dominant"]["cases"] == 4
    assert whole["flat_dominant"]["aligned_margin_symmetric"]["absolute"] == -10.0
    assert whole["aligned"]["symmetric_ci95"] is not None and whole["aligned"]["ci95"] is not None
    assert ev.summarise_photos([{"methods": cases[0]["methods"]}], measure="whole_object_measure")["aligned"][
        "cases"] == 0  # a case without the measure is left out, not an error


def test_flat_dominant_paints_every_part_one_flat_colour(scene):
    from furniture_colorizer.bridge import colorization

    plan = colorization.plan_object(scene["obj"], scene["record"]["category"], scene["reference"],
                                    library=scene["library"], seed=0)
    mats, _ = ev.method_materials("flat_dominant", plan, scene["library"], np.random.default_rng(0))
    assert len(mats) == len(plan.plans) and len({m.name for m in mats}) == 1
    palette = scene["reference"].palette
    heaviest = np.asarray(palette.colors[int(np.argmax(palette.weights))])
    base = next(n for n in mats[0].node_tree.nodes if n.type == "BSDF_PRINCIPLED").inputs["Base Color"]
    linear = np.where(heaviest <= 0.04045, heaviest / 12.92, ((heaviest + 0.055) / 1.055) ** 2.4)
    assert np.allclose(base.default_value[:3], linear, atol=1e-3)
    assert math.isfinite(scene["case"]["methods"]["flat_dominant"]["symmetric"])


def test_a_case_run_twice_gives_identical_numbers(scene):
    """The same case again (Cycles seed, K-means seeds, the case's own generators): the very same report."""
    again = ev.evaluate_case(bpy, scene["obj"], scene["record"]["category"], scene["reference"], scene["library"],
                             seed=0, workdir=scene["workdir"], case_key=scene["record"]["id"])
    assert again == scene["case"]
