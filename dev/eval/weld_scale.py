"""How welding holds up when the library's models are scaled or moved far from their origin.

`python -m dev.eval.weld_scale` prints, over the full model library (`make models`), how many models get
other components (core/components.py) than at scale 1: scaled by 1e-3 and 1e6 in single precision (as a
Blender mesh holds its positions), and scaled by 1e6 and moved by 1e6 (the single-piece tests' huge
coordinates), with the names of those that differ.
"""

from __future__ import annotations

import numpy as np

from furniture_colorizer.core import components

from .. import paths

CASES = {
    "x1e-3 (single precision)": lambda v: (v * np.float32(1e-3)).astype(np.float32),
    "x1e6 (single precision)": lambda v: (v * np.float32(1e6)).astype(np.float32),
    "x1e6 + 1e6": lambda v: v.astype(np.float64) * 1e6 + 1e6,
    "x1e6 + 1e6 (single precision)": lambda v: (v * np.float32(1e6) + np.float32(1e6)).astype(np.float32),
    "moved by 1e3 (1,000 times its size away)": lambda v: v.astype(np.float64) + 1e3 * np.ptp(v, axis=0).max(),
}


def library_files() -> list:
    return sorted(paths.MODELS.glob("*.npz")) + sorted(paths.OUTSIDE_MODELS.rglob("*.npz"))


def main() -> None:
    files = library_files()
    if not files:
        raise SystemExit("error: no model library in .cache (run `make models`)")
    differ = {case: [] for case in CASES}
    for path in files:
        with np.load(path, allow_pickle=False) as z:
            if "vertices" not in z.files:
                continue
            vertices, triangles = z["vertices"], z["triangles"].astype(np.int64)
        at_one = components.triangle_components(vertices, triangles)
        for case, move in CASES.items():
            if not np.array_equal(components.triangle_components(move(vertices), triangles), at_one):
                differ[case].append(path.stem)
    print(f"{len(files)} library models; components other than at scale 1:")
    for case, names in differ.items():
        print(f"  {case}: {len(names)}" + (f" ({', '.join(names)})" if names else ""))


if __name__ == "__main__":
    main()
