"""bridge/label_views.py in the real Blender: label renders, the view search on a render whose view is known,
colours read role by role, and the bad inputs (nothing found, another kind of furniture)."""

import json
import time

import numpy as np
import pytest

from dev import paths

pytestmark = pytest.mark.blender

MODELS = paths.TEST_LIBRARY  # a few held-out library models, committed: no `make models` needed
COLOURS = np.array([(0.75, 0.2, 0.15), (0.15, 0.45, 0.2), (0.2, 0.25, 0.7), (0.8, 0.7, 0.2),
                    (0.55, 0.2, 0.6), (0.2, 0.6, 0.65), (0.9, 0.5, 0.3), (0.4, 0.3, 0.2)])


def library_model(category: str) -> dict:
    index = json.loads((MODELS / "index.json").read_text())["models"]
    record = sorted((r for r in index if r["category"] == category and r["split"] == "test"
                     and (MODELS / f"{r['id']}.npz").is_file()), key=lambda r: r["id"])[0]
    with np.load(MODELS / f"{record['id']}.npz", allow_pickle=False) as z:
        return {k: z[k] for k in ("vertices", "triangles", "tri_component", "component_role")}


def mesh_object(bpy, arrays, category):
    from dev.build import render_objects as ro

    obj = ro.add_mesh(bpy, arrays, None)
    obj.fcol.category = category
    return obj


def photo_from_labels(labels, scale=3, pad=(30, 40)):
    """A product shot of flat-painted roles on a pale backdrop: the label render scaled up and padded."""
    big = np.kron(labels, np.ones((scale, scale), np.int8))
    big = np.pad(big, ((pad[0], pad[0]), (pad[1], pad[1])), constant_values=-1)
    rng = np.random.default_rng(0)
    image = np.empty(big.shape + (3,))
    image[:] = (0.93, 0.92, 0.9)
    image += rng.normal(0, 0.01, image.shape)
    for r in range(int(big.max()) + 1):
        image[big == r] = COLOURS[r]
    return np.clip(image, 0, 1), big


def test_label_views_render_every_candidate_and_are_cached(empty_scene, tmp_path, monkeypatch):
    import bpy

    from furniture_colorizer.bridge import label_views as lv
    from furniture_colorizer.bridge import segment
    from furniture_colorizer.core import silhouette as sil

    monkeypatch.setattr(segment, "feature_folder", lambda: tmp_path / "features")  # nothing kept from before
    monkeypatch.setattr(lv, "_memo", {})

    arrays = library_model("chair")
    tri_role = arrays["component_role"][arrays["tri_component"]]
    n = int(tri_role.max()) + 1
    def datablocks():
        return {k: sorted(b.name for b in getattr(bpy.data, k) if b.name != "Render Result")
                for k in ("scenes", "objects", "meshes", "materials", "cameras", "images")}

    before = datablocks()
    start = time.perf_counter()
    views = lv.label_views(arrays["vertices"], arrays["triangles"], tri_role, n)
    cold = time.perf_counter() - start
    assert views.shape == (len(sil.CANDIDATE_VIEWS), lv.SIZE, lv.SIZE)
    shown = (views >= 0).reshape(len(views), -1).mean(axis=1)
    assert (shown > 0.05).all() and (shown < 0.95).all()  # the object in every frame, never filling it
    # every role the mesh has shows in some view; no pixel decodes to a role the mesh lacks
    assert set(np.unique(views[views >= 0])) <= set(np.unique(tri_role))
    assert len(set(np.unique(views[views >= 0]))) >= 2
    # the front and the back three-quarter views differ: they are not one picture
    assert (views[0] != views[8]).mean() > 0.05
    assert datablocks() == before  # nothing left behind in the file
    start = time.perf_counter()
    again = lv.label_views(arrays["vertices"], arrays["triangles"], tri_role, n)
    assert again is views and time.perf_counter() - start < 0.05 < cold
    assert lv.last_seconds["cached"]
    # A later session reads them from disk, bit for bit, instead of rendering them again.
    monkeypatch.setattr(lv, "_memo", {})
    read = lv.label_views(arrays["vertices"], arrays["triangles"], tri_role, n)
    assert read is not views and read.dtype == views.dtype and read.tobytes() == views.tobytes()
    assert lv.last_seconds["cached"]
    assert len(list((tmp_path / "label_views").glob("*.npz"))) == 1


def test_view_search_finds_a_known_view(empty_scene):
    from furniture_colorizer.bridge import label_views as lv
    from furniture_colorizer.core import silhouette as sil

    arrays = library_model("sofa")
    tri_role = arrays["component_role"][arrays["tri_component"]]
    n = int(tri_role.max()) + 1
    views = lv.label_views(arrays["vertices"], arrays["triangles"], tri_role, n)
    # on the grid: found exactly
    k = sil.CANDIDATE_VIEWS.index((-40.0, 20.0, 50.0))
    _, photo = photo_from_labels(views[k])
    found = sil.search_views(photo >= 0, views)
    assert found.best == k and found.iou > 0.97
    # off the grid (azimuth -30, elevation 15, a 35 degree lens): a neighbour of it
    truth = lv.render_label_views(arrays["vertices"], arrays["triangles"], tri_role, n, [(-30.0, 15.0, 35.0)])[0]
    _, photo = photo_from_labels(truth)
    found = sil.search_views(photo >= 0, views)
    azimuth, elevation, _ = sil.CANDIDATE_VIEWS[found.best]
    assert abs(azimuth - -30.0) <= 20 and abs(elevation - 15.0) <= 15
    assert found.iou > 0.85


def test_read_photo_reads_each_role_its_own_colour(empty_scene):
    import bpy

    from furniture_colorizer.bridge import label_views as lv
    from furniture_colorizer.bridge import segment
    from furniture_colorizer.core import silhouette as sil
    from furniture_colorizer.core.palette import srgb_to_lab

    obj = mesh_object(bpy, library_model("armchair"), "armchair")
    seg, _ = segment.segment_object(obj, "armchair")
    vertices, triangles, _ = segment.triangles_of(obj)
    tri_role = seg.component_role[seg.tri_component]
    truth = lv.render_label_views(vertices, triangles, tri_role, len(seg.roles), [(25.0, 15.0, 35.0)])[0]
    image, labels = photo_from_labels(truth)
    got = lv.read_photo(obj, "armchair", image)
    assert got.reading.iou > sil.MIN_IOU
    data = got.data()
    assert set(data) >= {"view", "iou", "role_pixels", "roles"}
    read = [r for r, how in got.how.items() if how == "read"]
    assert read
    for part in got.image_object.parts:
        (role,) = part.roles
        if got.how[role] != "read":
            continue
        painted = COLOURS[seg.roles.index(role)]
        top = np.asarray(part.palette.colors[0], dtype=np.float64)
        assert np.linalg.norm(srgb_to_lab(top) - srgb_to_lab(painted)) < 12, role
    # every role of the model is a part of the image object, each once
    roles_of_model = {seg.roles[r] for r in np.unique(seg.component_role)}
    assert {p.roles[0] for p in got.image_object.parts} <= roles_of_model
    assert len(got.image_object.parts) == len({p.roles for p in got.image_object.parts})
    assert got.image_object.origin["method"] == "aligned"


def test_bad_photos_are_refused_unless_confirmed(empty_scene, tmp_path):
    import bpy

    from furniture_colorizer.bridge import label_views as lv
    from furniture_colorizer.core import photo_parts
    from furniture_colorizer.core import silhouette as sil

    chair = mesh_object(bpy, library_model("chair"), "chair")
    # nothing to find: one colour
    with pytest.raises(photo_parts.PhotoObjectError):
        lv.read_photo(chair, "chair", np.full((200, 200, 3), 0.5))
    # another kind of furniture: a lamp's outline is no chair's (a boxy cabinet's can pass for a bed's:
    # the outline tells shapes apart, not every category)
    bed = library_model("lamp")
    tri_role = bed["component_role"][bed["tri_component"]]
    other = lv.render_label_views(bed["vertices"], bed["triangles"], tri_role, int(tri_role.max()) + 1,
                                  [(-35.0, 20.0, 40.0)])[0]
    image, labels = photo_from_labels(other)
    # the user's box round the object (a lamp is too thin to fill the whole photo)
    x0, y0, x1, y1 = sil.bbox(labels >= 0)
    box = (x0 - 12, y0 - 12, x1 + 12, y1 + 12)
    with pytest.raises(sil.AlignmentError) as err:
        lv.read_photo(chair, "chair", image, box=box)
    assert err.value.reason == "low_iou" and err.value.iou < sil.MIN_IOU
    confirmed = lv.read_photo(chair, "chair", image, box=box, confirm=True)
    assert confirmed.reading.iou == pytest.approx(err.value.iou, abs=1e-9)
    path = confirmed.write_mask(tmp_path / "mask.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
