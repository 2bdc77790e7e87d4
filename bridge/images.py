"""Reading image files into numpy through Blender's own image loader.

Every file comes out the same way, whatever its bit depth: sRGB-encoded
values in [0, 1] with straight alpha, top row first, at most MAX_SIDE pixels
on the long side.

- 8-bit files (PNG, JPEG, ...) are kept by Blender as bytes, the values as
  stored. 16-bit PNG and TIFF are kept as floats, and Blender converts float
  buffers to linear light and premultiplies their alpha on load, which made a
  16-bit photo read far darker than its 8-bit copy. Marking the image as
  Non-Color before its pixels are loaded keeps the values as stored, for both.
- Float formats (OpenEXR, Radiance HDR) hold linear light: their buffer is
  read as loaded (linear, premultiplied) and encoded to sRGB here.

A file Blender cannot decode gives an image without pixels (size 0), and is
refused as such. A damaged file (a truncated JPEG, say) still decodes, into
whatever the decoder filled in, and the decoder says so only on the
process's stderr, in its own fixed form: decoder_complaints listens there
while a file is decoded and keeps the decoders' reports of damage (not their
warnings about a whole file), so such a file is refused with the decoder's
words rather than read silently.
"""

import os
import re
import sys
import tempfile
from contextlib import contextmanager

import bpy
import numpy as np

from ..core.errors import PaletteError
from ..core.palette import PALETTE_SIZE

# Images are downscaled on load to at most this many pixels on the long side
# (by Blender, averaging the pixels under each new one, before numpy sees them).
# Nothing downstream needs more: a palette is K-means on a 4,096-pixel sample
# (core/palette.MAX_SAMPLES), and a photo's object is segmented at 320 pixels
# on the long side of its crop (core/photo_parts.WORK_SIDE), so 1024 still
# gives a crop a third of the photo wide its full working size. An 8000x8000
# photo then takes 64 MB as numpy floats instead of 1 GB, and what comes after
# runs on a million pixels instead of 64 million.
MAX_SIDE = 1024
# Fewer pixels than a palette has colours: nothing to read a theme or an object from.
MIN_PIXELS = PALETTE_SIZE

# Files that hold linear light, by Blender's format name and by file name.
LINEAR_FORMATS = {"OPEN_EXR", "OPEN_EXR_MULTILAYER", "HDR"}
LINEAR_EXTENSIONS = {".exr", ".hdr"}


# A decoder that met damage yet gave pixels says so on stderr, each in its own fixed form and at its own
# level: these are the forms of the reports that mean the pixels are not all the file's. A decoder's warning
# about a whole file (libtiff's "Warning, ...", libpng's "libpng warning: ..."), libjpeg's about its ICC
# profile, and whatever else is written meanwhile, decide nothing.
DAMAGE_REPORTS = (
    # Blender's own log (5.0 and later), at error level, from its image readers: "00:00.320  image.read  | ERROR"
    re.compile(r"^[\d:.]+\s+(image|imbuf)[\w.]*\s+\|\s*(?P<report>(ERROR|FATAL)\b.*)$"),
    # Blender 4.5's WebP reader, which logs without a level
    re.compile(r"^(?P<report>WebP: .+)$"),
    # libjpeg's warnings that data was missing or unreadable and made up
    re.compile(r"^(?P<report>Corrupt JPEG data: (?!bad ICC marker).*|Premature end of JPEG file"
               r"|Invalid SOS parameters for sequential JPEG|Inconsistent progression sequence .*)$"),
    # libpng's and libtiff's errors ("TIFFReadEncodedStrip: Read error ...", "LZWDecode: Not enough data ...")
    re.compile(r"^(?P<report>libpng error: .+)$"),
    re.compile(r"^(?P<report>(TIFF\w*|\w+Decode): (?!Warning, ).+)$"),
)


def damage_report(line: str) -> str | None:
    """What a decoder reports of damage in one line of stderr, or None when the line is no such report."""
    for form in DAMAGE_REPORTS:
        found = form.match(line.strip())
        if found:
            return found.group("report").strip()
    return None


@contextmanager
def decoder_complaints():
    """Inside the `with`, what anyone writes to stderr is caught; after it, the list yielded holds the decoders'
    reports of damage among it (damage_report). Everything caught is passed on to stderr."""
    said = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to listen on (a windowed Blender without a console): nothing to hear
        yield said
        return
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        try:
            yield said
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            caught.seek(0)
            text = caught.read()
            if text:
                os.write(2, text)
            reports = (damage_report(line) for line in text.decode("utf-8", "replace").splitlines())
            said.extend(report for report in reports if report)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function, on linear values clipped to [0, 1]."""
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1.0 / 2.4) - 0.055).astype(np.float32)


def read_pixels(path, max_side: int = MAX_SIDE, min_side: int = 1) -> np.ndarray:
    """(H, W, 4) float32 pixels of an image file: sRGB, straight alpha, top row first.

    Images larger than `max_side` on their long side are downscaled to it,
    keeping their aspect ratio; one that would then be under `min_side` pixels
    on its short side is refused (by the file's own size). The image is loaded
    as a temporary datablock and removed again, so reading a file leaves
    nothing behind in the blend file. Raises PaletteError for a missing,
    unreadable, damaged or too small file.
    """
    path = os.fspath(path)
    name = os.path.basename(path)
    if not os.path.isfile(path):
        raise PaletteError(f"no such image file: {path}")
    if os.path.getsize(path) == 0:
        raise PaletteError(f"{name} is an empty file (0 bytes), not an image")
    try:
        image = bpy.data.images.load(path, check_existing=False)
    except RuntimeError as exc:
        raise PaletteError(f"{name} is not an image Blender can read ({exc})") from None
    try:
        with decoder_complaints() as said:
            # Before any pixel is decoded (asking Blender for the file format decodes them,
            # and changing the colour space afterwards decodes them again), so by the name.
            as_stored = os.path.splitext(path)[1].lower() not in LINEAR_EXTENSIONS
            if as_stored:
                image.colorspace_settings.name = "Non-Color"
            width, height = image.size  # decodes the pixels
        linear = image.file_format in LINEAR_FORMATS
        premultiplied = linear and not as_stored  # Blender's float buffers are, unless Non-Color
        if width == 0 or height == 0 or not image.has_data:
            raise PaletteError(f"{name} is not an image Blender can read" + (f" ({said[0]})" if said else ""))
        if said:
            raise PaletteError(f"{name} is damaged, the decoder says: {said[0]}")
        if width * height < MIN_PIXELS:
            raise PaletteError(f"{name} is {width}x{height} pixels: too small to read a palette "
                               f"or a piece of furniture from")
        if max(width, height) > max_side:
            scale = max_side / max(width, height)
            scaled = max(1, round(width * scale)), max(1, round(height * scale))
            if min(scaled) < min_side:
                raise PaletteError(f"{name} is {width}x{height} pixels: too narrow to read a piece of furniture "
                                   f"from (at least {min_side} pixels on the short side once scaled to "
                                   f"{max_side} on the long one)")
            width, height = scaled
            image.scale(width, height)
        channels = image.channels
        pixels = np.empty(width * height * channels, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    # Blender keeps the bottom row first; photos are read top first (part heights depend on it).
    pixels = pixels.reshape(height, width, channels)[::-1]
    if channels == 3:
        pixels = np.concatenate([pixels, np.ones_like(pixels[..., :1])], axis=2)
    elif channels == 1:
        pixels = np.concatenate([np.repeat(pixels, 3, axis=2), np.ones_like(pixels)], axis=2)
    elif channels == 2:
        pixels = np.concatenate([np.repeat(pixels[..., :1], 3, axis=2), pixels[..., 1:]], axis=2)
    if linear:
        alpha = pixels[..., 3:]
        color = pixels[..., :3]
        if premultiplied:
            color = np.divide(color, alpha, out=np.zeros_like(color), where=alpha > 0)
        pixels = np.concatenate([linear_to_srgb(color), np.clip(alpha, 0.0, 1.0)], axis=2)
    return np.ascontiguousarray(pixels)
