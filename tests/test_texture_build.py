"""The pure parts of tools/build_textures.py on synthetic inputs.

Nothing here reads the Sweet Home 3D cache or the shared data; files are
written only under pytest's tmp_path.
"""

import io
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageDraw, ImageFilter, ImageFont

TOOLS = Path(__file__).resolve().parents[1] / "tools"
sys.path.insert(0, str(TOOLS))

import build_textures as bt  # noqa: E402
import texture_sources as ts  # noqa: E402

RNG = np.random.default_rng(7)


# ------------------------------------------------------------------ contact sheets

def _sheet(rows: list[list[tuple]]) -> tuple[np.ndarray, list[list[tuple]]]:
    """A contact sheet laid out like ambientCG's: 7 cells of 144 px a row, 176 px row pitch.

    Each swatch is (width, height, rgb or 'noise', name); returns the sheet and the true boxes.
    """
    h = 32 + 176 * len(rows)
    im = Image.new("RGB", (1024, h), (255, 255, 255))
    names = []
    truth = []
    for r, row in enumerate(rows):
        boxes = []
        for c, (w, hh, fill, name) in enumerate(row):
            x0, y0 = 16 + 144 * c, 16 + 176 * r
            if fill == "noise":
                tile = Image.fromarray(RNG.integers(40, 200, (hh, w, 3), dtype=np.uint8))
            else:
                tile = Image.new("RGB", (w, hh), fill)
            im.paste(tile, (x0, y0))
            boxes.append((y0, y0 + hh, x0, x0 + w))
            names.append((x0 + 64, y0 + 135, name))
        truth.append(boxes)
    # a faint blur, as WebP leaves a halo around every swatch; then the names in black
    im = im.filter(ImageFilter.GaussianBlur(0.7))
    draw = ImageDraw.Draw(im)
    font = ImageFont.load_default(size=11)
    for cx, y, name in names:
        draw.text((cx - draw.textlength(name, font=font) / 2, y), name, fill=(0, 0, 0), font=font)
    return np.asarray(im), truth


def _close(found, true, tol=3):
    return all(abs(a - b) <= tol for a, b in zip(found, true))


def test_gutters_split_a_sheet_with_light_narrow_and_dark_swatches():
    full = [(128, 128, "noise", f"Wood{i:03d}") for i in range(1, 8)]
    full[2] = (128, 128, (249, 249, 249), "Porcelain001")        # near-white, like Porcelain
    full[4] = (64, 128, "noise", "AVeryLongAssetName004")       # narrower than its name
    last = [(128, 128, (10, 10, 10), "Dark001"), (128, 64, "noise", "Short002"), (128, 32, "noise", "Strip003")]
    rgb, truth = _sheet([full, last])
    layout = ts.split_contact_sheet(rgb)
    assert [len(r) for r in layout.rows] == [7, 3]
    assert layout.labels == [7, 3]
    assert ts.check_layout(layout, rgb.shape[0]) == []
    for found_row, true_row in zip(layout.rows, truth):
        for found, true in zip(found_row, true_row):
            assert _close(found, true), (found, true)
    # the names are not part of any swatch, even under the narrow one
    y0, y1, x0, x1 = layout.rows[0][4]
    assert x1 - x0 <= 66 and y1 <= 16 + 128 + 2


def test_check_layout_flags_a_short_row_and_missing_names():
    rgb, _ = _sheet([[(128, 128, "noise", f"A{i}") for i in range(6)],
                     [(128, 128, "noise", "B0")]])
    problems = ts.check_layout(ts.split_contact_sheet(rgb), rgb.shape[0])
    assert any("row 1 has 6 swatches" in p for p in problems)
    bad = ts.SheetLayout(rows=[[(0, 1, 0, 1)] * 7], labels=[5])
    assert any("5 names" in p for p in ts.check_layout(bad, 208))


# ------------------------------------------------------------------ tileability

def _periodic(size=128, seed=0) -> np.ndarray:
    """Smooth random texture made of whole periods: tiles without a seam."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    img = np.zeros((size, size, 3))
    for _ in range(12):
        fx, fy = rng.integers(1, 9, 2)
        img += rng.uniform(0.02, 0.08, 3) * np.sin(2 * np.pi * (fx * x + fy * y) + rng.uniform(0, 6.28))[..., None]
    return np.clip(0.5 + img, 0, 1)


def _pil(a: np.ndarray) -> Image.Image:
    return Image.fromarray(np.round(np.clip(a, 0, 1) * 255).astype(np.uint8))


def test_a_periodic_texture_is_tileable():
    img = _pil(_periodic())
    assert bt.baked_reasons(img) == []
    assert bt.tileability(bt.to_float(img))["seam"] < bt.SEAM_MAX


def test_a_texture_whose_borders_do_not_match_shows_a_seam():
    a = _periodic()
    ramp = np.linspace(-0.25, 0.25, a.shape[1])[None, :, None]     # dark left, light right
    img = _pil(a + ramp)
    assert "seam" in bt.baked_reasons(img)


def test_tiles_cut_at_the_grout_line_still_tile():
    # 4x4 tiles of 32 px with a 2-px grout line along the left and top of every tile
    a = np.full((128, 128, 3), 0.8) + 0.02 * RNG.standard_normal((128, 128, 3))
    a[:, ::32][:, :, :] = 0.3
    a[:, 1::32] = 0.3
    a[::32] = 0.3
    a[1::32] = 0.3
    assert bt.baked_reasons(_pil(a)) == []


def test_islands_on_a_flat_background_are_baked():
    a = np.ones((128, 128, 3))                          # white background fill
    a[20:60, 10:70] = _periodic(128, 1)[20:60, 10:70]    # two painted islands
    a[80:120, 60:120] = [0.6, 0.2, 0.1]
    reasons = bt.baked_reasons(_pil(a))
    assert "flat" in reasons or "patchy" in reasons


def test_an_atlas_of_two_materials_is_patchy_even_when_its_borders_match():
    a = _periodic(128, 2)
    a[:, 32:96] = _periodic(128, 5)[:, 32:96] * [0.5, 0.6, 1.0]     # a blue material in the middle
    m = bt.tileability(bt.to_float(_pil(a)))
    assert m["seam"] < bt.SEAM_MAX                                  # left|right and top|bottom match
    assert bt.baked_reasons(_pil(a)) == ["patchy"]


def test_uv_tiling_relaxes_the_seam_limit_only_a_little():
    a = _periodic()
    mild = _pil(a + np.linspace(-0.04, 0.04, 128)[None, :, None])
    seam = bt.tileability(bt.to_float(mild))["seam"]
    assert bt.SEAM_MAX < seam < bt.SEAM_MAX_TILED, seam     # the fixture sits between the two limits
    assert "seam" in bt.baked_reasons(mild, uv_span=1.0)
    assert "seam" not in bt.baked_reasons(mild, uv_span=4.0)


def test_small_and_cut_out_images_are_left_out():
    assert "too_small" in bt.baked_reasons(_pil(_periodic(16)))
    rgba = _pil(_periodic()).convert("RGBA")
    alpha = np.full((128, 128), 255, np.uint8)
    alpha[:, :64] = 0
    rgba.putalpha(Image.fromarray(alpha))
    assert "cut_out" in bt.baked_reasons(rgba)


# ------------------------------------------------------------------ dedupe

def _jpeg_copy(img: Image.Image, size: int, quality: int) -> Image.Image:
    buf = io.BytesIO()
    img.resize((size, size), Image.LANCZOS).save(buf, "JPEG", quality=quality)
    return Image.open(io.BytesIO(buf.getvalue())).convert("RGB")


def test_dedupe_merges_a_recompressed_copy_and_keeps_the_first():
    a = _pil(_periodic(256, 3))
    b = _pil(_periodic(256, 4))
    sigs = [bt.signature(x) for x in (a, b, _jpeg_copy(a, 180, 85), _jpeg_copy(b, 512, 90))]
    assert bt.dedupe(sigs) == [None, None, 0, 1]


def test_dedupe_keeps_swatches_of_the_same_colour_but_different_structure():
    flat = np.full((128, 128, 3), 0.5)
    stripes = flat.copy()
    stripes[:, (np.arange(128) // 4) % 2 == 0] = 0.3
    stripes[:, (np.arange(128) // 4) % 2 == 1] = 0.7      # same mean colour, 8-px stripes
    other = flat + 0.02                          # slightly lighter flat: the same swatch to the eye
    sigs = [bt.signature(_pil(x)) for x in (flat, stripes, other)]
    assert bt.dedupe(sigs) == [None, None, 0]
    assert bt.dedupe([]) == []


# ------------------------------------------------------------------ Sweet Home 3D readers

def test_obj_uv_statistics_give_the_size_of_one_repeat(tmp_path):
    # a 200 x 100 cm floor quad whose UVs repeat the image 4 x 2 times: one repeat is 50 cm
    obj = tmp_path / "floor.obj"
    obj.write_text("\n".join([
        "v 0 0 0", "v 200 0 0", "v 200 0 100", "v 0 0 100",
        "vt 0 0", "vt 4 0", "vt 4 2", "vt 0 2",
        "usemtl wood", "f 1/1 2/2 3/3 4/4",
        "usemtl other", "f 1/1/1 2/2/1 3/3/1",
        "usemtl wood", "f 1//1 2//1 3//1",        # no UVs: ignored
    ]) + "\n")
    stats = ts.obj_stats(obj, {"wood"})
    wood = stats.materials["wood"]
    assert wood.faces == 1
    assert wood.uv_span == pytest.approx(4.0)
    assert wood.cm_per_uv == pytest.approx(50.0)
    assert stats.extents == (200.0, 0.0, 100.0)
    assert bt.tile_from_uv([wood.cm_per_uv], "wood") == pytest.approx(0.5)
    assert bt.tile_from_uv([1.0], "wood") == 1.0      # 1 cm is no material scale: category default


def test_properties_and_mtl_parsing(tmp_path):
    props = tmp_path / "c.properties"
    props.write_bytes("# comment\nname#1=Caf\\u00e9 table\nmodel#1=/a/\\\n  b.obj\nwidth#1=80\nname#2=Bed\n"
                      .encode("latin-1"))
    entries = ts.catalog_entries(ts.read_properties(props))
    assert entries[0] == {"name": "Café table", "model": "/a/b.obj", "width": "80", "number": 1}
    assert entries[1]["name"] == "Bed"
    mtl = tmp_path / "m.mtl"
    mtl.write_text("newmtl a\r\nKd 1 1 1\r\nmap_Kd C:/Users/x/My Textures/Oak.JPG\r\nnewmtl b\r\n")
    assert ts.read_mtl(mtl) == {"a": "C:/Users/x/My Textures/Oak.JPG"}
    (tmp_path / "oak.jpg").write_bytes(b"")
    assert ts.resolve_image(tmp_path, "C:/Users/x/My Textures/Oak.JPG") == tmp_path / "oak.jpg"


def test_texture_jargon_does_not_make_wood_a_tile():
    from core import materials

    assert materials.guess_from_names("alder_tileable") == "tile"     # what core alone says
    use = ts.TextureUse("L", "m", "Table", "Office", "", "alder_wood_tileable", Path("alder_tileable.jpg"),
                        ts.MaterialUV(), 1.0)
    assert materials.guess_from_names(*bt._use_names(use)) == "wood"


def test_garden_rocks_are_outdoor_but_a_rocking_chair_is_not():
    def use(image, material, model):
        return ts.TextureUse("L", "m", model, "", "", material, Path(image), ts.MaterialUV(), 1.0)

    assert bt._is_outdoor(use("rock01.jpg", "Material", "Rock"))
    assert bt._is_outdoor(use("1K-cave_rock_1-diffuse.jpg", "stone", "Stone lantern"))
    assert bt._is_outdoor(use("texture.jpg", "LeavesAndBark", "Tree"))
    assert not bt._is_outdoor(use("wood.jpg", "rocking_chair_wood", "Rocking chair"))
