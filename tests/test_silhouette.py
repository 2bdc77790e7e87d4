"""core/silhouette.py: the view search, reading colours by role, the bad inputs, the mask PNG."""

import struct
import zlib

import numpy as np
import pytest

from furniture_colorizer.core import silhouette as sil
from furniture_colorizer.core.palette import srgb_to_lab


def ellipse(shape, centre, axes, value=0):
    h, w = shape
    y, x = np.mgrid[:h, :w]
    inside = ((x - centre[0]) / axes[0]) ** 2 + ((y - centre[1]) / axes[1]) ** 2 <= 1
    out = np.full(shape, -1, np.int8)
    out[inside] = value
    return out


def two_role_views():
    """Label 'renders' of differing shapes: wide, tall, round, and an L; role 1 is the top third of each."""
    views = []
    for axes in ((40, 15), (15, 40), (30, 30), (40, 30), (25, 40)):
        v = ellipse((96, 96), (48, 48), axes)
        rows = np.nonzero((v >= 0).any(axis=1))[0]
        v[(v >= 0) & (np.arange(96)[:, None] < rows[0] + (rows[-1] - rows[0]) // 3)] = 1
        views.append(v)
    ell = np.full((96, 96), -1, np.int8)
    ell[10:86, 10:30] = 0
    ell[66:86, 10:80] = 1
    views.append(ell)
    return np.stack(views)


def photo_of(view, scale, offset, shape=(320, 330)):
    """The view scaled by `scale` (nearest) and placed at `offset` in a larger frame: a photo's mask."""
    big = np.kron(view, np.ones((scale, scale), np.int8))
    out = np.full(shape, -1, np.int8)
    oy, ox = offset
    out[oy:oy + big.shape[0], ox:ox + big.shape[1]] = big[:shape[0] - oy, :shape[1] - ox]
    return out


def test_decode_labels_reads_exact_colours_and_rejects_blends():
    rgba = np.zeros((2, 3, 4), np.uint8)
    rgba[0, 0] = (*sil.LABEL_COLOURS[0], 255)
    rgba[0, 1] = (*sil.LABEL_COLOURS[2], 255)
    rgba[0, 2] = (128, 128, 128, 255)        # a blend: no role
    rgba[1, 0] = (*sil.LABEL_COLOURS[1], 128)  # partly covered
    labels = sil.decode_labels(rgba, 3)
    assert labels.tolist() == [[0, 2, -1], [-1, -1, -1]]


@pytest.mark.parametrize("k", range(6))
def test_search_finds_the_view_a_mask_was_made_from(k):
    views = two_role_views()
    photo = photo_of(views[k], 3, (7, 11))
    found = sil.search_views(photo >= 0, views)
    assert found.best == k
    assert found.iou > 0.97
    others = np.delete(found.ious, k)
    assert found.ious[k] > others.max()
    aligned = sil.warp(views[k], found.transform, photo.shape)
    # the aligned labels land on the photo's roles, not only its outline
    both = (aligned >= 0) & (photo >= 0)
    assert np.mean(aligned[both] == photo[both]) > 0.97


def test_a_mask_unlike_every_view_is_low_confidence():
    views = two_role_views()[:3]  # ellipses only
    mask = np.zeros((200, 200), bool)
    mask[20:180, 20:40] = True  # a thin bar and a wide foot: like none of them
    mask[160:180, 20:180] = True
    image = np.full((200, 200, 3), 0.5)
    reading = sil.read_roles(image, mask, views, ("frame", "seat"), views=sil.CANDIDATE_VIEWS[:3])
    assert reading.iou < sil.MIN_IOU
    with pytest.raises(sil.AlignmentError) as err:
        sil.check_confidence(reading)
    assert err.value.reason == "low_iou" and "confirm" in str(err.value)


def test_empty_mask_and_no_views_are_refused():
    views = two_role_views()
    with pytest.raises(sil.AlignmentError):
        sil.search_views(np.zeros((50, 50), bool), views)
    with pytest.raises(sil.AlignmentError):
        sil.search_views(np.ones((50, 50), bool), np.zeros((0, 96, 96), np.int8))


def painted(labels, colours, background=(0.9, 0.9, 0.88)):
    image = np.empty(labels.shape + (3,))
    image[:] = background
    for r, c in enumerate(colours):
        image[labels == r] = c
    return image


def test_roles_read_their_own_colours_with_edges_and_shadows_dropped():
    views = two_role_views()
    photo = photo_of(views[3], 3, (20, 10))
    red, blue = (0.8, 0.1, 0.1), (0.1, 0.2, 0.7)
    image = painted(photo, (red, blue))
    # a shadow across role 0: much darker than the rest of it
    shadow = (photo == 0) & (np.arange(photo.shape[1])[None, :] % 40 < 6)
    image[shadow] *= 0.25
    reading = sil.read_roles(image, photo >= 0, views, ("frame", "seat"), views=sil.CANDIDATE_VIEWS[:6])
    assert reading.view == 3 and reading.iou > 0.97
    assert reading.pixel_counts["frame"] > 1000 and reading.pixel_counts["seat"] > 500
    frame_pixels = reading.role_masks[0]
    assert not (frame_pixels & shadow).any()  # the shadow was dropped
    edge = (photo >= 0) & ~np.pad((photo >= 0)[1:-1, 1:-1] & (photo >= 0)[:-2, 1:-1] & (photo >= 0)[2:, 1:-1]
                                  & (photo >= 0)[1:-1, :-2] & (photo >= 0)[1:-1, 2:], 1)
    assert not (frame_pixels & edge).any()  # nor the outline
    for role, colour in (("frame", red), ("seat", blue)):
        top = np.asarray(reading.palettes[role].colors[0])
        assert np.linalg.norm(srgb_to_lab(top) - srgb_to_lab(np.array(colour))) < 3
    data = reading.data()
    assert data["view"]["index"] == 3 and data["roles_read"] == ["frame", "seat"]


def test_without_shadow_rejection_the_shadow_counts():
    image = np.full((40, 40, 3), 0.7)
    image[:, :8] = 0.1
    mask = np.ones((40, 40), bool)
    assert sil.dark_pixels(image, mask)[:, :8].all()
    assert not sil.dark_pixels(image, mask)[:, 10:].any()


def test_role_assignment_votes_for_the_photo_part_under_each_role():
    views = two_role_views()
    photo = photo_of(views[0], 3, (30, 30))
    image = painted(photo, ((0.6, 0.5, 0.3), (0.2, 0.2, 0.2)))
    reading = sil.read_roles(image, photo >= 0, views, ("frame", "cushion"), views=sil.CANDIDATE_VIEWS[:6])
    parts = np.where(photo == 1, 0, photo)  # the photo's part 0 is the role-1 region, part 1... none: swap
    parts = np.where(photo == 0, 1, parts)
    assert sil.role_assignment(reading, parts, ("frame", "cushion")) == {"frame": 1, "cushion": 0}


def read_png(data: bytes) -> np.ndarray:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, size = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        assert struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])[0] == zlib.crc32(kind + body)
        if kind == b"IHDR":
            size = struct.unpack(">II", body[:8])
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h = size
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    assert (raw[:, 0] == 0).all()
    return raw[:, 1:].reshape(h, w, 3)


def test_the_mask_png_shows_what_was_read(tmp_path):
    views = two_role_views()
    photo = photo_of(views[2], 2, (5, 5), shape=(210, 200))
    image = painted(photo, ((0.5, 0.5, 0.5), (0.5, 0.5, 0.5)))
    reading = sil.read_roles(image, photo >= 0, views, ("frame", "seat"), views=sil.CANDIDATE_VIEWS[:6])
    path = sil.write_mask_png(tmp_path / "sub" / "mask.png", image, reading)
    pixels = read_png(path.read_bytes())
    assert pixels.shape == (210, 200, 3)
    expected = sil.overlay(image, reading)
    assert np.array_equal(pixels, expected)
    # outside the mask dimmed, role 0's read pixels tinted red, role 1's green
    assert pixels[0, 0].max() < 0.5 * 0.9 * 255
    r0 = reading.role_masks[0]
    assert (pixels[r0][:, 0].astype(int) > pixels[r0][:, 1].astype(int) + 50).all()
    with pytest.raises(ValueError):
        sil.write_png(tmp_path / "bad.png", np.zeros((4, 4), np.uint8))


class _Library:
    """A texture library stand-in: wood comes only in browns, paint has no gamut (it takes any colour)."""

    def gamut(self, category):
        from furniture_colorizer.core import recolour

        browns = [(0.45, 0.3, 0.18), (0.6, 0.42, 0.25), (0.3, 0.2, 0.12), (0.7, 0.55, 0.35), (0.5, 0.38, 0.3)]
        return recolour.Gamut(browns) if category == "wood" else None


def test_a_white_or_black_part_of_a_wooden_role_is_planned_as_paint():
    from furniture_colorizer.core.palette import Palette

    def palette(rgb):
        return Palette(np.tile(rgb, (5, 1)), np.full(5, 0.2))

    lib = _Library()
    assert sil.reachable_material(("top",), palette((0.95, 0.95, 0.96)), lib) == sil.PAINTED
    assert sil.reachable_material(("frame",), palette((0.03, 0.03, 0.03)), lib) == sil.PAINTED
    assert sil.reachable_material(("top",), palette((0.5, 0.35, 0.2)), lib) is None  # a wood colour: wood
    assert sil.reachable_material(("seat",), palette((0.95, 0.95, 0.96)), lib) is None  # fabric takes any colour
    assert sil.reachable_material(("top",), palette((0.95, 0.95, 0.96)), None) is None
