"""What is kept on disk reads back bit for bit, and anything damaged or hostile is computed again, never run."""

import os
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.bridge import kept
from furniture_colorizer.core import layout_arrays, photo_match, theme_adapt
from furniture_colorizer.core.array_store import ArrayStore, code_digest
from furniture_colorizer.core.database import Database

DATABASE = Path(__file__).resolve().parents[1] / "database"


@pytest.fixture(scope="module")
def db():
    return Database.load(DATABASE)


def test_entries_read_back_exactly(tmp_path):
    store = ArrayStore(tmp_path)
    arrays = {"a": np.arange(6, dtype=np.float64).reshape(2, 3) / 7, "b": np.array(["x", "yz"]), "c": np.int8([-1])}
    store.put("k", arrays)
    got = store.get("k")
    assert sorted(got) == sorted(arrays)
    assert all(got[k].dtype == v.dtype and got[k].tobytes() == v.tobytes() for k, v in arrays.items())
    assert store.get("other") is None
    assert not list(tmp_path.glob(".*"))  # no partial file left behind


def test_damaged_or_hostile_entries_are_not_trusted(tmp_path):
    store = ArrayStore(tmp_path)
    store.put("k", {"a": np.ones(1000)})
    data = (tmp_path / "k.npz").read_bytes()
    (tmp_path / "k.npz").write_bytes(data[: len(data) // 2])
    assert store.get("k") is None
    marker = tmp_path / "executed"

    class Payload:
        def __reduce__(self):
            return os.system, (f"touch {marker}",)

    np.savez(tmp_path / "h.npz", a=np.array([Payload()], dtype=object))
    assert store.get("h") is None
    assert not marker.exists()


def test_an_unwritable_folder_only_costs_time(tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    store = ArrayStore(blocked / "store")
    store.put("k", {"a": np.ones(3)})  # no error
    assert store.get("k") is None


def test_the_code_digest_follows_the_source(tmp_path):
    assert code_digest(theme_adapt) == code_digest(theme_adapt)
    assert code_digest(theme_adapt) != code_digest(photo_match)


def test_layouts_read_back_bit_for_bit(db):
    objects = sorted(db.image_objects.values(), key=lambda o: o.id)
    layouts = [theme_adapt.layout(o) for o in objects]
    back = layout_arrays.from_arrays(layout_arrays.to_arrays(layouts), len(objects))
    fields = ("sources", "entry_part", "natural_sources", "entry_natural")
    for a, b in zip(layouts, back):
        assert (a.parts, a.natural, a.natural_categories) == (b.parts, b.natural, b.natural_categories)
        for f in fields:
            x, y = getattr(a, f), getattr(b, f)
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), f
    assert any(lay.natural for lay in layouts) and any(lay.parts for lay in layouts)
    assert layout_arrays.from_arrays(layout_arrays.to_arrays(layouts), len(objects) - 1) is None


def test_the_layout_key_follows_the_content(db):
    objects = sorted(db.of_category("chair"), key=lambda o: o.id)[:20]
    key = layout_arrays.content_key(objects)
    assert layout_arrays.content_key(list(objects)) == key
    assert layout_arrays.content_key(objects[::-1]) != key
    first = objects[0]
    shifted = theme_adapt.replace(first, palette=type(first.palette)(first.palette.colors * 0.5, first.palette.weights))
    assert layout_arrays.content_key([shifted] + objects[1:]) != key


def test_a_kept_adapter_gives_the_computed_palettes(db, tmp_path):
    objects = sorted(db.of_category("sofa"), key=lambda o: o.id)
    theme = np.array([[0.15, 0.27, 0.33], [0.16, 0.62, 0.56], [0.91, 0.77, 0.42], [0.96, 0.64, 0.38],
                      [0.91, 0.44, 0.32]])
    computed = theme_adapt.Adapter().palettes(objects, theme, 0.8)
    store = ArrayStore(tmp_path)
    first = theme_adapt.Adapter(store=store).palettes(objects, theme, 0.8)   # computes and keeps the layouts
    assert len(list(tmp_path.glob("*.npz"))) == 1
    again = theme_adapt.Adapter(store=store).palettes(objects, theme, 0.8)   # reads them
    assert computed.tobytes() == first.tobytes() == again.tobytes()


def test_role_stats_and_photo_matches_read_back_exactly():
    stats = [photo_match.RoleStats("seat", 0.4000000000000001, 0.3, (0.1, 0.5)),
             photo_match.RoleStats("back", 0.6, 0.7, (0.2, 1.0))]
    assert kept.role_stats_of(kept.role_stats_arrays(stats)) == stats

    class Photo:
        def __init__(self, n):
            self.parts = [None] * n

    photos = [Photo(2), Photo(1)]
    matches = [((("seat", "back"), ("legs",)), 0.25), (((),), 1.0)]
    assert kept.photo_matches_of(kept.photo_matches_arrays(matches), photos) == matches
    assert kept.photo_matches_of(kept.photo_matches_arrays(matches), photos[::-1]) is None
