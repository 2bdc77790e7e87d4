"""One options object per action, built from the panel's settings or from command-line arguments.

Its field names are the scene settings' own (props.FCOL_PG_settings), so the
bridge's loaders (database, texture library, scheme model), which read
`settings.database_path` and the like, take an Options as they take the
settings.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import math

from ..core.palette import DEFAULT_SPACE, PALETTE_SIZE
from ..core.errors import ColorizerError
from ..core.theme_adapt import DEFAULT_STRENGTH

SPACES = ("lab", "rgb")


@dataclass(frozen=True)
class Options:
    randomize: bool = False          # a seeded random swatch among the top M instead of the nearest
    seed: int = 0                    # of that pick, and of photo segmentation
    color_space: str = DEFAULT_SPACE
    database_path: str = ""          # "" = the bundled database
    library_path: str = ""           # "" = the bundled texture library
    scheme_beta: float = 1.0         # weight of E_S
    scheme_gamma: float = 10.0       # weight of E_C
    scheme_seed: int = 0             # of the MCMC sampler
    scheme_count: int = 10           # ranked samples kept
    scheme_max_seconds: float = 20.0
    scheme_max_sweeps: int = 400
    theme_strength: float = DEFAULT_STRENGTH  # 0: the paper's retrieval; 1: recolourable parts on theme colours

    def __post_init__(self):
        if self.color_space not in SPACES:
            raise ColorizerError(f"Unknown colour space {self.color_space!r} (expected {' or '.join(SPACES)})")
        for name in ("seed", "scheme_seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ColorizerError(f"{name.replace('_', ' ')} must be a whole number of at least 0, got {value!r}")
        if not isinstance(self.scheme_count, int) or isinstance(self.scheme_count, bool) or self.scheme_count < 1:
            raise ColorizerError(f"the number of samples must be at least 1, got {self.scheme_count!r}")
        if not self.scheme_max_seconds > 0 or not self.scheme_max_sweeps >= 1:
            raise ColorizerError("the sampler's time and sweep caps must be positive")
        if self.scheme_beta < 0 or self.scheme_gamma < 0:
            raise ColorizerError("beta and gamma must be at least 0")
        strength = self.theme_strength
        if (isinstance(strength, bool) or not isinstance(strength, (int, float)) or not math.isfinite(strength)
                or not 0.0 <= strength <= 1.0):
            raise ColorizerError(f"the theme strength must be a number from 0 to 1, got {strength!r}")

    @classmethod
    def from_settings(cls, settings, **overrides) -> "Options":
        """The options the panel shows (Scene.fcol), with `overrides` on top."""
        values = {f.name: getattr(settings, f.name) for f in fields(cls) if hasattr(settings, f.name)}
        return cls(**{**values, **overrides})

    def but(self, **changes) -> "Options":
        return replace(self, **changes)


def box_corners(box) -> tuple | None:
    """(x0, y0, x1, y1), what the photo action takes, of a box given as X Y W H: left, top, width and height in
    pixels from the photo's top left corner, the panel's Box, the commands' --box and a job list's "box" alike.
    None or all zeros: None (the object is found in the whole photo)."""
    if not box or not any(box):
        return None
    x, y, w, h = box
    return x, y, x + w, y + h


def theme_rgb(theme) -> list:
    """Five sRGB triples in 0-1, checked."""
    colors = [tuple(float(v) for v in c[:3]) for c in theme]
    if len(colors) != PALETTE_SIZE or any(len(c) != 3 or not all(0.0 <= v <= 1.0 for v in c) for c in colors):
        raise ColorizerError(f"A theme is {PALETTE_SIZE} colours with components between 0 and 1")
    return colors
