"""The model library's category mapping and part-role rules as pure functions, and a quick real build.

The rules run on small meshes made of boxes shaped like real furniture
(sizes in metres, front towards -Y, Z up, as the library stores models).
"""

import json

import numpy as np
import pytest

from dev.build import model_library as ml
from dev.paths import ROOT

SH3D = ROOT / ".cache" / "sh3d"


def entry(name, category="Living room", w=100.0, d=50.0, h=75.0, french="", library="Scopia", rotation=None):
    return ml.Entry(library=library, index=1, name=name, sh3d_category=category, model="/scopia/x/x.obj",
                    width=w, depth=d, height=h, rotation=rotation, localized={"fr": french})


# --- category mapping --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, category, expected", [
    ("Bedside table", "Bedroom", "nightstand"),
    ("Desk lamp", "Lights", "lamp"),
    ("Bar stool", "Living room", "chair"),
    ("Baby high chair", "Kitchen", "chair"),
    ("Bunk bed", "Bedroom", "bed"),
    ("Crib", "Bedroom", "bed"),
    ("Corner sofa", "Living room", "sofa"),
    ("Relax chair", "Exterior", "armchair"),
    ("Small upper cabinet", "Kitchen", "cabinet"),
    ("Washbasin with cabinet", "Bathroom", "cabinet"),
    ("Vertical shelves", "Living room", "bookcase"),
    ("Television cabinet", "Living room", "tv_stand"),
    ("Wardrobe", "Bedroom", "wardrobe"),
    ("Oriental rug", "Living room", "rug"),
    ("Curtains", "Miscellaneous", "curtain"),
    ("Coffee table", "Living room", "coffee_table"),
    ("Pool table", "Miscellaneous", None),
    ("Table fan", "Miscellaneous", None),
    ("Island bath", "Bathroom", None),
    ("Street lamp", "Lights", None),
    ("Deck chair", "Exterior", None),
    ("Teddy bear", "Bedroom", None),
    ("Chair", "Doors and windows", None),
])
def test_map_category_by_name(name, category, expected):
    assert ml.map_category(entry(name, category))[0] == expected


def test_a_plain_table_is_resolved_by_french_name_then_size():
    assert ml.map_category(entry("Table", french="Table basse", h=75))[0] == "coffee_table"
    assert ml.map_category(entry("Wooden table", french="Bureau"))[0] == "desk"
    assert ml.map_category(entry("Table", category="Office"))[0] == "desk"
    assert ml.map_category(entry("Table", w=120, d=60, h=45))[0] == "coffee_table"
    assert ml.map_category(entry("Table", w=60, d=60, h=72))[0] == "side_table"
    assert ml.map_category(entry("Table", w=160, d=90, h=75))[0] == "dining_table"


def test_read_properties_escapes_and_continuations(tmp_path):
    path = tmp_path / "c.properties"
    path.write_bytes(b"# comment\nname#1=Lit d\\u00e9 bois\ncategory#1 = Chambre\nmodel#1=/a/b/\\\n    c.obj\n"
                     b"width#1:90\nname#2=Caf\xe9\n")
    props = ml.read_properties(path)
    assert props["name#1"] == "Lit dé bois" and props["category#1"] == "Chambre"
    assert props["model#1"] == "/a/b/c.obj" and props["width#1"] == "90" and props["name#2"] == "Café"
    entries = ml.catalog_entries("Scopia", props)
    assert [e.index for e in entries] == [1] and entries[0].width == 90.0


def test_entry_ids_follow_the_folder():
    e = ml.Entry("BlendSwap-CC-0", 3, "Bed", "Bedroom", "/blendswap-cc-0/bed1/bed1.obj", 1, 1, 1)
    assert e.id == "sh3d-blendswap-cc0-bed1"
    d = ml.Entry("Default", 1, "Bed", "Bedroom", "/com/eteks/sweethome3d/io/resources/bed140x190.obj", 1, 1, 1)
    assert d.id == "sh3d-default-bed140x190"


def test_to_metres_z_up_sizes_rotates_and_keeps_the_front_at_minus_y():
    # A box in file units (say inches), Y up; one marker vertex at the front (+z in Sweet Home 3D).
    v = np.array([[0, 0, 0], [10, 0, 0], [0, 20, 0], [0, 0, 30], [10, 20, 30]], float)
    out = ml.to_metres_z_up(v, entry("x", w=100, d=300, h=200))
    assert np.allclose(out.max(axis=0) - out.min(axis=0), [1.0, 3.0, 2.0])
    assert out[:, 2].min() == pytest.approx(0.0)  # on the floor
    assert out[3, 1] == pytest.approx(-1.5)  # the front vertex faces -Y
    # modelRotation '0 0 -1 0 1 0 1 0 0' (a Scopia chair): x' = -z, z' = x
    rotated = ml.to_metres_z_up(v, entry("x", w=300, d=100, h=200, rotation=(0, 0, -1, 0, 1, 0, 1, 0, 0)))
    assert np.allclose(rotated.max(axis=0) - rotated.min(axis=0), [3.0, 1.0, 2.0])


# --- names -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("category, name, expected", [
    ("bed", "almohada_izq", "pillow"),
    ("bed", "Sabana.001", "bedclothes"),
    ("bed", "colchon", "mattress"),
    ("bed", "cojin", "pillow"),  # a cushion on a bed is a pillow
    ("sofa", "cojines", "cushion"),
    ("chair", "Pied_2", "legs"),
    ("chair", "Achterpoten_Cube.355", "legs"),
    ("chair", "legno_scuro", None),  # Italian wood, not a leg
    ("chair", "Schienale_rosso", "back"),
    ("chair", "Assise_&_Dossier", "seat"),
    ("armchair", "armrest_L", "arms"),
    ("dining_table", "Plateau_1", "top"),
    ("dining_table", "tablecloth", "top"),
    ("cabinet", "Door-Handles-Upper", "handle"),
    ("cabinet", "Door-and-Drawers-Right", "drawer"),
    ("cabinet", "tiroir_bas", "drawer"),
    ("wardrobe", "PuertaCorredera", "door"),
    ("lamp", "abat-jour", "shade"),
    ("lamp", "Light-Ceiling-Fitting", None),
    ("curtain", "tringle", "rod"),
    ("bookcase", "Cube.004_Cube.012", None),
])
def test_role_from_names(category, name, expected):
    assert ml.role_from_names(category, name) == expected


def test_a_group_holding_the_whole_model_is_no_part_name():
    groups = ["wheel_chair_Cylinder", "cushion"]
    comp_group = np.array([0, 0, 0, 0, 1])
    area = np.array([3.0, 3.0, 3.0, 3.0, 1.0])
    assert ml.own_group_names(comp_group, groups, area) == ["", "", "", "", "cushion"]
    # one big shade holding most of a lamp's surface is still the shade's own name
    assert ml.own_group_names(np.array([0, 1]), ["Lamp-shade", "cable"], np.array([9.0, 1.0])) == [
        "Lamp-shade", "cable"]


# --- geometric rules on boxes ---------------------------------------------------------------------------------


def box(lo, hi):
    """A closed box mesh (8 vertices, 12 triangles)."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], float)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [(a, b, c) for a, b, c, d in faces] + [(a, c, d) for a, b, c, d in faces]
    return v, np.array(tris)


def assemble(boxes):
    """(vertices, triangles, tri_component) of separate boxes."""
    vs, ts, comp = [], [], []
    for i, (lo, hi) in enumerate(boxes):
        v, t = box(lo, hi)
        ts.append(t + sum(len(x) for x in vs))
        vs.append(v)
        comp.append(np.full(len(t), i))
    return np.concatenate(vs), np.concatenate(ts), np.concatenate(comp)


def features_of(boxes):
    v, t, c = assemble(boxes)
    return ml.component_features(v, t, c, len(boxes))


def label(category, boxes, material_categories, groups=None, materials=None, opacity=None, overrides=None,
          comp_material=None):
    f = features_of(boxes)
    n = len(boxes)
    comp_material = np.arange(n) if comp_material is None else np.asarray(comp_material)
    n_mat = int(comp_material.max()) + 1
    names = materials or [f"Material.{i:03d}" for i in range(n_mat)]
    opacity = np.ones(n_mat) if opacity is None else np.asarray(opacity)
    transparent = (opacity < 0.75) | np.array([m == "glass" for m in material_categories])
    return ml.label_components(category, f, comp_material, groups or [""] * n, names, [None] * n_mat,
                               list(material_categories), transparent, overrides)


TABLE = [((-0.8, -0.45, 0.72), (0.8, 0.45, 0.75))] + [
    ((x - 0.03, y - 0.03, 0.0), (x + 0.03, y + 0.03, 0.72)) for x in (-0.7, 0.7) for y in (-0.35, 0.35)] + [
    ((-0.7, -0.36, 0.64), (0.7, -0.34, 0.72))]  # an apron under the top


def test_table_top_legs_and_the_rest_is_base():
    roles_, sources = label("dining_table", TABLE, ["wood"] * 6)
    assert roles_ == ["top", "legs", "legs", "legs", "legs", "base"]
    assert sources == ["rules"] * 5 + ["default"]


def test_a_transparent_top_is_glass():
    roles_, _ = label("coffee_table", TABLE, ["paint"] * 6, opacity=[0.5, 1, 1, 1, 1, 1])
    assert roles_[0] == "glass"


CHAIR = [
    ((-0.22, -0.22, 0.43), (0.22, 0.22, 0.47)),  # seat
    ((-0.22, 0.18, 0.5), (0.22, 0.22, 0.9)),  # back, behind the seat (+Y)
] + [((x - 0.02, y - 0.02, 0.0), (x + 0.02, y + 0.02, 0.43)) for x in (-0.2, 0.2) for y in (-0.2, 0.2)] + [
    ((-0.1, -0.1, 0.47), (0.1, 0.1, 0.52)),  # a small cushion on the seat
]


def test_chair_seat_back_legs_and_cushion():
    roles_, sources = label("chair", CHAIR, ["wood"] * 6 + ["fabric"])
    assert roles_ == ["seat", "back", "legs", "legs", "legs", "legs", "cushion"]
    assert set(sources) == {"rules"}


def test_names_beat_rules_except_generic_or_upholstered_names():
    groups = ["", "", "pata_1", "frame", "", "", ""]
    roles_, sources = label("chair", CHAIR, ["wood"] * 6 + ["fabric"], groups=groups)
    assert roles_[2] == "legs" and sources[2] == "names"
    assert roles_[3] == "legs" and sources[3] == "rules"  # 'frame' is the bulk: the rule refines it
    # A material named for the back that also covers the seat: the seat is a seat.
    roles_, sources = label("chair", CHAIR, ["paint", "wood", "fabric"], materials=["Schienale_rosso", "m1", "m2"],
                            comp_material=[0, 0, 1, 1, 1, 1, 2])
    assert roles_[:2] == ["seat", "back"] and sources[:2] == ["rules", "names"]


def test_overrides_win_by_index_or_material():
    roles_, sources = label("chair", CHAIR, ["wood"] * 6 + ["fabric"], overrides={"1": "frame"})
    assert roles_[1] == "frame" and sources[1] == "overrides"
    roles_, sources = label("chair", CHAIR, ["wood"] * 6 + ["fabric"], materials=[f"m{i}" for i in range(7)],
                            overrides={"material:m6": "seat"})
    assert roles_[6] == "seat" and sources[6] == "overrides"
    roles_, _ = label("chair", CHAIR, ["wood"] * 6 + ["fabric"], overrides={"1": "not-a-role"})
    assert roles_[1] == "back"  # an override outside the vocabulary is ignored


def test_the_reviewed_overrides_name_components_and_known_roles():
    # An override outside the vocabulary is ignored, so a typo in the reviewed file would pass unseen.
    from furniture_colorizer.core import roles

    known = {r for c in roles.CATEGORIES for r in c.roles}
    overrides = ml.load_overrides()
    assert overrides, "the reviewed overrides file is missing"
    for model_id, entries in overrides.items():
        assert model_id.startswith("sh3d-"), model_id
        for key, role in entries.items():
            if key.startswith("_"):
                continue
            assert key.isdigit() or key.startswith("material:"), (model_id, key)
            assert role in known, (model_id, key, role)


BED = [
    ((-0.8, -1.0, 0.0), (0.8, 1.0, 0.3)),  # frame box
    ((-0.75, -0.95, 0.3), (0.75, 0.95, 0.5)),  # mattress on it
    ((-0.8, -0.9, 0.35), (0.8, 0.8, 0.55)),  # duvet, reaching higher, over the sides
    ((-0.6, 0.6, 0.5), (-0.1, 0.9, 0.62)),  # pillows at the head end (+Y)
    ((0.1, 0.6, 0.5), (0.6, 0.9, 0.62)),
    ((-0.8, 0.97, 0.0), (0.8, 1.0, 1.0)),  # headboard
]


def test_bed_mattress_bedclothes_pillows_headboard():
    roles_, _ = label("bed", BED, ["wood", "paint", "fabric", "fabric", "fabric", "wood"])
    assert roles_ == ["frame", "mattress", "bedclothes", "pillow", "pillow", "headboard"]


def test_hard_materials_are_never_bedding():
    roles_, _ = label("bed", BED, ["wood", "wood", "wood", "metal", "metal", "wood"])
    assert "mattress" not in roles_ and "pillow" not in roles_


CABINET = [
    ((-0.4, -0.28, 0.0), (0.4, 0.3, 0.9)),  # body
    ((-0.38, -0.3, 0.05), (0.0, -0.28, 0.6)),  # two doors at the front (-Y)
    ((0.0, -0.3, 0.05), (0.38, -0.28, 0.6)),
    ((-0.38, -0.3, 0.65), (0.38, -0.28, 0.85)),  # a drawer front, wider than tall
    ((-0.05, -0.33, 0.7), (0.05, -0.3, 0.72)),  # its handle
]


def test_cabinet_doors_drawer_handle_body():
    roles_, _ = label("cabinet", CABINET, ["wood", "paint", "paint", "paint", "metal"])
    assert roles_ == ["body", "door", "door", "drawer", "handle"]


def test_grouping_spreads_what_a_part_is_not_where_it_is():
    # Both doors share a material; only one is named: the other becomes a door by grouping.
    roles_, sources = label("cabinet", CABINET, ["wood", "paint", "paint", "metal"],
                            groups=["", "door_left", "Cube.003", "", ""], comp_material=[0, 1, 1, 2, 3])
    assert roles_[2] == "door"
    # A positional name (legs) does not spread to the rest of its material.
    roles_, sources = label("chair", CHAIR[:6], ["wood"], groups=["", "", "pata", "", "", ""],
                            comp_material=[0] * 6)
    assert roles_[2] == "legs" and "grouping" not in sources


def test_grouping_does_not_give_a_big_piece_the_role_of_small_ones():
    # a cupboard's body and two drawer sides inside it, all in one white
    pieces = [((-0.4, -0.3, 0.0), (0.4, 0.3, 1.5)), ((-0.31, -0.25, 0.1), (-0.3, 0.25, 0.25)),
              ((0.3, -0.25, 0.1), (0.31, 0.25, 0.25))]
    roles_, sources = label("cabinet", pieces, ["paint"], groups=["Cupboard", "drawer_side", ""],
                            comp_material=[0, 0, 0])
    assert roles_[0] == "body" and sources[0] == "default"
    assert roles_[2] == "drawer" and sources[2] == "grouping"


LAMP = [
    ((-0.1, -0.1, 0.0), (0.1, 0.1, 0.03)),  # base
    ((-0.01, -0.01, 0.03), (0.01, 0.01, 0.4)),  # stem
    ((-0.2, -0.2, 0.35), (0.2, 0.2, 0.6)),  # shade
]


def test_lamp_base_stem_shade_and_hanging_lamp():
    roles_, _ = label("lamp", LAMP, ["metal", "metal", "fabric"])
    assert roles_ == ["base", "stem", "shade"]
    pendant = [((-0.05, -0.05, 0.95), (0.05, 0.05, 1.0)), ((-0.005, -0.005, 0.3), (0.005, 0.005, 0.95)),
               ((-0.25, -0.25, 0.0), (0.25, 0.25, 0.3))]
    f = features_of(pendant)
    assert ml.lamp_rules(f, np.zeros(3, bool), np.zeros(3, bool), hanging=True) == ["base", "stem", "shade"]


def test_curtain_rod_and_fabric():
    pieces = [((-1.0, -0.02, 2.45), (1.0, 0.02, 2.5)), ((-1.0, -0.05, 0.0), (-0.2, 0.05, 2.44)),
              ((0.2, -0.05, 0.0), (1.0, 0.05, 2.44))]
    roles_, _ = label("curtain", pieces, ["metal", "fabric", "fabric"])
    assert roles_ == ["rod", "curtain", "curtain"]


# --- one model, skips and the cache ---------------------------------------------------------------------------


def write_model(root, text, name="thing", size=(45, 50, 90)):
    folder = root / "catalogs" / "Scopia" / "scopia" / name
    folder.mkdir(parents=True)
    (folder / f"{name}.obj").write_text(text)
    return ml.Entry("Scopia", 1, name, "Living room", f"/scopia/{name}/{name}.obj", *size)


def test_unusable_models_are_skipped_with_a_reason(tmp_path):
    out = tmp_path / "out"
    single = write_model(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n",
                         "single")
    empty = write_model(tmp_path, "v 0 0 0\nv 1 0 0\n", "empty")
    missing = ml.Entry("Scopia", 1, "Chair", "Living room", "/scopia/nope/nope.obj", 45, 50, 90)
    reasons = [ml.process((tmp_path, out, e, "chair", {}))["skip"]["reason"] for e in (single, empty, missing)]
    assert reasons == ["single component", "no faces", "model file missing"]


def test_a_model_is_built_once_then_cached(tmp_path):
    out = tmp_path / "out"
    boxes = TABLE  # boxes that touch only face to face, so they stay separate components
    v, t, _ = assemble(boxes)
    text = "".join(f"v {x} {z} {-y}\n" for x, y, z in v * 100) + "g Mesa\n" + "".join(
        f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in t)
    e = write_model(tmp_path, text, "tablex", size=(160, 90, 75))
    first = ml.process((tmp_path, out, e, "dining_table", {}))
    assert not first["cached"] and first["record"]["n_components"] == len(boxes)
    assert [c["role"] for c in first["record"]["components"]] == ["top", "legs", "legs", "legs", "legs", "base"]
    assert ml.process((tmp_path, out, e, "dining_table", {}))["cached"]
    again = ml.process((tmp_path, out, e, "dining_table", {"1": "base"}))  # a new override: rebuilt
    assert not again["cached"] and again["record"]["components"][1]["role"] == "base"
    data = np.load(out / f"{e.id}.npz", allow_pickle=False)
    assert data["vertices"].dtype == np.float32 and data["triangles"].dtype == np.int32
    assert data["component_role"].dtype == np.int16 and len(data["component_role"]) == len(boxes)
    assert not list(out.glob(".*.tmp"))  # no temp file left behind


# --- a quick build on the real Sweet Home 3D cache ----------------------------------------------------------


@pytest.mark.network  # the Sweet Home 3D package, downloaded by `make sh3d` on a clean machine
@pytest.mark.skipif(not (SH3D / "catalogs").is_dir(), reason="no Sweet Home 3D cache (make sh3d)")
def test_quick_build_on_real_models(tmp_path, capsys):
    out = tmp_path / "models"
    assert ml.main(["--sh3d", str(SH3D), "--out", str(out), "--quick", "--jobs", "1"]) == 0
    index = json.loads((out / "index.json").read_text())
    assert index["schema"] == ml.SCHEMA and index["version"] == ml.SCHEMA_VERSION
    models = {m["id"]: m for m in index["models"]}
    assert set(models) == set(ml.QUICK_IDS)
    assert {m["category"] for m in models.values()} == {"chair", "dining_table", "bed"}
    for m in models.values():
        data = np.load(out / f"{m['id']}.npz", allow_pickle=False)
        vocabulary = index["roles"][m["category"]]
        assert data["triangles"].shape == (m["n_triangles"], 3)
        assert data["tri_component"].max() + 1 == m["n_components"] == len(data["component_role"])
        assert data["triangles"].max() < len(data["vertices"])
        assert [vocabulary[r] for r in data["component_role"]] == [c["role"] for c in m["components"]]
        assert m["split"] == "train" and m["licence"] == "CC0-1.0"
        size = data["vertices"].max(axis=0) - data["vertices"].min(axis=0)
        assert np.allclose(size, m["size_m"], atol=0.01)  # metres, as the catalog sizes it
        assert abs(sum(m["role_area_shares"].values()) - 1) < 0.01
    bed = models["sh3d-blendswap-cc0-bed1"]
    assert {"mattress", "pillow", "bedclothes"} <= set(bed["role_area_shares"])
    assert "top" in models["sh3d-blendswap-cc0-oakTable"]["role_area_shares"]
    assert {"seat", "legs"} <= set(models["sh3d-blendswap-cc0-oakChair"]["role_area_shares"])
    capsys.readouterr()
    assert ml.main(["--sh3d", str(SH3D), "--out", str(out), "--quick", "--jobs", "1"]) == 0
    assert "rebuilt 0" in capsys.readouterr().out  # the second run is all cache
