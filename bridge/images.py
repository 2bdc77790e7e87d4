"""Reading image files into numpy through Blender's own image loader."""

import os

import bpy
import numpy as np

from ..core.errors import PaletteError


def read_pixels(path) -> np.ndarray:
    """(H, W, 4) float pixels of an image file, top row first, as stored (sRGB for 8-bit files).

    The image is loaded as a temporary datablock and removed again, so reading
    a file leaves nothing behind in the blend file.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise PaletteError(f"no such image file: {path}")
    try:
        image = bpy.data.images.load(path, check_existing=False)
    except RuntimeError as exc:
        raise PaletteError(f"{os.path.basename(path)} is not an image Blender can read ({exc})") from None
    try:
        width, height = image.size
        if width == 0 or height == 0 or not image.has_data:
            raise PaletteError(f"{os.path.basename(path)} is not an image Blender can read")
        pixels = np.empty(width * height * image.channels, dtype=np.float32)
        image.pixels.foreach_get(pixels)
        # Blender keeps the bottom row first; photos are read top first (part heights depend on it).
        pixels = pixels.reshape(height, width, image.channels)[::-1]
    finally:
        bpy.data.images.remove(image)
    if pixels.shape[2] == 3:
        pixels = np.concatenate([pixels, np.ones_like(pixels[..., :1])], axis=2)
    elif pixels.shape[2] == 1:
        pixels = np.concatenate([np.repeat(pixels, 3, axis=2), np.ones_like(pixels)], axis=2)
    elif pixels.shape[2] == 2:
        pixels = np.concatenate([np.repeat(pixels[..., :1], 3, axis=2), pixels[..., 1:]], axis=2)
    return pixels
