"""Render image objects from one real labelled model: exact role masks, parts by material, palettes.

Needs the full model library and its Sweet Home 3D textures (make models), marked `library`.
"""

import json

import numpy as np
import pytest
from PIL import Image

from dev import paths

bpy = pytest.importorskip("bpy")

MODELS = paths.MODELS
SH3D = paths.SH3D

from dev.build import render_objects as ro  # noqa: E402

pytestmark = [pytest.mark.blender, pytest.mark.library]


def pick_model(records: list) -> dict:
    """The smallest textured model whose materials split it into two or more parts (a real test of both)."""
    def usable(r):
        textured = any(m.get("texture") and m.get("texture_found") for m in r["materials"])
        return textured and len(ro.model_parts(r)) >= 2 and (MODELS / f"{r['id']}.npz").is_file()

    candidates = sorted((r for r in records if usable(r)), key=lambda r: (r["n_triangles"], r["id"]))
    if not candidates:
        pytest.skip("no textured multi-part model in the library")
    return candidates[0]


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    index = MODELS / "index.json"
    record = pick_model(json.loads(index.read_text())["models"])
    out = tmp_path_factory.mktemp("renders")
    for folder in ("views", "thumbs"):
        (out / folder).mkdir()
    result = ro.render_model(bpy, record, MODELS, SH3D, out)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return record, result, out


def test_every_view_renders_without_skips(rendered):
    record, result, out = rendered
    assert result["skips"] == []  # a label pixel that decodes to no role would be a skip
    assert [o["id"] for o in result["objects"]] == [f"render-{record['id']}-v{k}" for k in range(len(ro.VIEWS))]
    for o in result["objects"]:
        assert o["source"] == "render" and o["model"] == record["id"]
        assert o["split"] == record["split"] and o["category"] == record["category"]
        assert o["licence"] == record["licence"] and o["creator"] == record["creator"]


def test_texture_coordinates_come_from_the_obj(rendered):
    record, result, _ = rendered
    arrays = ro.load_arrays(MODELS / f"{record['id']}.npz", record)
    uv = ro.corner_uvs(SH3D, record, arrays["triangles"])
    assert uv is not None and uv.shape == (len(arrays["triangles"]), 3, 2)
    assert np.ptp(uv) > 0  # not all zero: the OBJ's vt were read
    assert not any("Kd used" in n for n in result["notes"])


def test_label_masks_hold_only_the_models_roles(rendered):
    record, result, out = rendered
    vocabulary = ro.roles.category(record["category"]).roles
    model_roles = {vocabulary.index(c["role"]) for c in record["components"]}
    for o in result["objects"]:
        labels = np.asarray(Image.open(out / o["image"]["labels"])).astype(int) - 1
        beauty = np.asarray(Image.open(out / o["image"]["beauty"]))
        assert labels.shape == beauty.shape[:2] == (ro.RESOLUTION, ro.RESOLUTION)
        present = set(np.unique(labels[labels >= 0]).tolist())
        assert present and present <= model_roles
        # The label pass and the beauty pass see the same silhouette.
        fg, seen = labels >= 0, beauty[..., 3] > 127
        assert (fg & seen).sum() / (fg | seen).sum() > 0.9
        assert o["mask"]["pixels"] == int(fg.sum())


def test_decoding_rejects_blended_label_pixels():
    rgba = np.zeros((2, 3, 4), dtype=np.uint8)
    rgba[0, 0] = (*ro.LABEL_COLOURS[1], 255)
    rgba[0, 1] = (*ro.LABEL_COLOURS[0], 255)
    rgba[0, 2] = (*ro.LABEL_COLOURS[0], 128)  # an anti-aliased edge
    rgba[1, 0] = (128, 128, 128, 255)  # a blend of two role colours
    labels, invalid = ro.decode_labels(rgba, 3)
    assert labels[0, 0] == 1 and labels[0, 1] == 0 and labels[1, 1] == -1
    assert invalid == 2


def test_parts_group_roles_by_their_main_material():
    record = {"category": "chair", "materials": [{"material_category": "wood"}, {"material_category": "fabric"},
                                                 {"material_category": None}],
              "components": [{"role": "frame", "material": 0, "area": 1.0}, {"role": "legs", "material": 0, "area": 1.0},
                             {"role": "seat", "material": 1, "area": 2.0}, {"role": "back", "material": 1, "area": 0.5},
                             {"role": "back", "material": 0, "area": 0.1}, {"role": "arms", "material": 2, "area": 1.0}]}
    parts = ro.model_parts(record)
    # The sliver of wood on the back does not pull the upholstery into the wooden part.
    assert [p["roles"] for p in parts] == [["frame", "legs"], ["seat", "back"], ["arms"]]
    assert [p["material_category"] for p in parts] == ["wood", "fabric", None]


def test_parts_are_consistent_with_the_models_materials(rendered):
    record, result, _ = rendered
    part_of_material = {}
    for o in result["objects"]:
        groups = [set(p["roles"]) for p in o["parts"]]
        for a in range(len(groups)):
            for b in range(a + 1, len(groups)):
                assert not groups[a] & groups[b]
        assert set().union(*groups).isdisjoint(o["hidden_roles"])
        assert set().union(*groups) | set(o["hidden_roles"]) == {c["role"] for c in record["components"]}
        role_part = {r: i for i, g in enumerate(groups) for r in g}
        # Every part is led by one material, and each role sits with the material covering most of it.
        for role, i in role_part.items():
            areas = {}
            for c in record["components"]:
                if c["role"] == role:
                    areas[c["material"]] = areas.get(c["material"], 0.0) + c["area"]
            main = max(areas, key=areas.get)
            assert part_of_material.setdefault((o["id"], main), i) == i
        names = {m["name"] for m in record["materials"]}
        for p in o["parts"]:
            assert p["materials"] and set(p["materials"]) <= names


def test_part_areas_layout_and_palettes(rendered):
    _, result, out = rendered
    for o in result["objects"]:
        areas = [p["area"] for p in o["parts"]]
        hidden = sum(o["role_areas"].get(r, 0.0) for r in o["hidden_roles"])
        assert all(a >= ro.MIN_PART_SHARE for a in areas)
        assert sum(areas) + hidden == pytest.approx(1.0, abs=0.01)
        for p in o["parts"] + [o]:
            palette = p["palette"]
            assert len(palette["colors"]) == 5 and len(palette["weights"]) == 5
            assert all(c.startswith("#") and len(c) == 7 for c in palette["colors"])
            # The five largest of the K-means bins, each with its share of the region's pixels.
            weights = palette["weights"]
            assert weights == sorted(weights, reverse=True) and weights[0] > 0 and sum(weights) <= 1.001
        for p in o["parts"]:
            assert 0.0 <= p["centroid_y"] <= 1.0 and 0.0 < p["extent_y"] <= 1.0
        with Image.open(out / o["thumbnail"]) as thumb:
            assert thumb.format == "JPEG" and thumb.size == (ro.THUMB_SIZE, ro.THUMB_SIZE)


def test_obj_reader_gives_texture_coordinates_per_triangle_corner():
    from furniture_colorizer.core import obj

    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
            "vt 0 0\nvt 1 0\nvt 1 1 0\nvt 0 1\n"
            "f 1/1/1 2/2/1 3/3/1 4/4/1\n"  # a quad: two fan triangles
            "f 1//1 2//1 3//1\n"  # no texture coordinates
            "f -4/-4 -3/-3 -2/-2\n"  # relative indices
            "f 1/9 2/2 3\n")  # an index past the vt read so far, and a bare corner
    mesh = obj.parse_obj(text)
    assert mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 1, 2], [0, 1, 2]]
    assert mesh.tri_texcoords.tolist() == [[0, 1, 2], [0, 2, 3], [-1, -1, -1], [0, 1, 2], [-1, 1, -1]]
    assert mesh.texcoords.tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]] and mesh.n_texcoords == 4


def test_a_face_given_twice_is_drawn_once(rendered):
    # Both sides of a thin panel on the same corners render in black shards in Cycles; one of them goes.
    record, _, _ = rendered
    arrays = ro.load_arrays(MODELS / f"{record['id']}.npz", record)
    n = len(arrays["triangles"])
    twice = {**arrays, "triangles": np.concatenate([arrays["triangles"], arrays["triangles"][:5, ::-1]]),
             **{k: np.concatenate([arrays[k], arrays[k][:5]]) for k in ("tri_component", "tri_material")}}
    uv = np.arange((n + 5) * 6, dtype=np.float32).reshape(n + 5, 3, 2)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    model = ro.add_mesh(bpy, twice, uv)
    kept, kept_uv, repeats = ro.without_repeated_faces(bpy, model, twice, uv)
    assert repeats == 5 and "model" not in bpy.data.objects
    for key in ("triangles", "tri_component", "tri_material"):
        assert np.array_equal(kept[key], arrays[key])
    assert np.array_equal(kept_uv, uv[:n])
    again = ro.add_mesh(bpy, kept, kept_uv)
    assert ro.without_repeated_faces(bpy, again, kept, kept_uv)[2] == 0
    bpy.ops.wm.read_factory_settings(use_empty=True)


def test_the_outside_rugs_come_with_their_folder_and_creator(tmp_path):
    source = paths.OUTSIDE_MODELS / "kenney_furniture_kit"
    found = ro.outside_rugs(paths.OUTSIDE_MODELS)
    assert [r["id"] for _, r in found] == list(ro.OUTSIDE_RUGS["kenney_furniture_kit"][1])
    assert all(folder == source and r["creator"] == "Kenney" and r["category"] == "rug" for folder, r in found)
    (tmp_path / "kenney_furniture_kit").mkdir()
    index = json.loads((source / "index.json").read_text())
    index["models"] = [m for m in index["models"] if m["id"] != "kenney-rugRound"]
    (tmp_path / "kenney_furniture_kit" / "index.json").write_text(json.dumps(index))
    with pytest.raises(SystemExit, match="error: .* has no kenney-rugRound"):
        ro.outside_rugs(tmp_path)
