"""Benchmarks that print numbers and write reports/bench.json (not timed tests).

    .venv/bin/python tools/bench.py [--out reports/bench.json] [--repeats 30]

palette_512_ms: median time of one palette of a 512x512 region of a real room
photo (COCO), the shipped extraction (K-means K=50 over a seeded pixel sample).
Beside it, in the same process, the baseline of K-means over every pixel, the
ratio between the two, and how far the sampled palette lies from the full one.
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import package  # noqa: E402

package.load()
from furniture_colorizer.core import palette  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PHOTOS = ROOT.parent / "shared" / "data" / "photos" / "coco_indoor" / "images"


def _regions(count=5):
    """512x512 centre crops of real room photos, as float RGB."""
    from PIL import Image

    regions = []
    for path in sorted(PHOTOS.glob("*.jpg"))[:count]:
        image = Image.open(path).convert("RGB")
        scale = 512 / min(image.size)
        image = image.resize((max(512, round(image.width * scale)), max(512, round(image.height * scale))))
        left, top = (image.width - 512) // 2, (image.height - 512) // 2
        regions.append(np.asarray(image.crop((left, top, left + 512, top + 512)), dtype=np.float64) / 255.0)
    if not regions:
        raise SystemExit(f"no photos found in {PHOTOS}")
    return regions


def _median_ms(fn, regions, repeats):
    times = []
    for i in range(repeats):
        region = regions[i % len(regions)]
        start = time.perf_counter()
        fn(region)
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times)


def bench_palette(repeats):
    regions = _regions()
    palette.extract_palette(regions[0])  # warm-up: imports and thread pools
    shipped = _median_ms(lambda r: palette.extract_palette(r, seed=0), regions, repeats)
    full = _median_ms(lambda r: palette.extract_palette(r, seed=0, max_samples=512 * 512), regions,
                      max(3, repeats // 10))
    gaps = []
    for region in regions:
        a = palette.extract_palette(region, seed=0)
        b = palette.extract_palette(region, seed=0, max_samples=512 * 512)
        gaps.append(palette.palette_distance(a.colors, b.colors, "lab") / palette.PALETTE_SIZE)
    return {
        "palette_512_ms": round(shipped, 2),
        "palette_512_all_pixels_ms": round(full, 2),
        "palette_512_speedup_vs_all_pixels": round(full / shipped, 2),
        "palette_512_sampled_vs_all_pixels_mean_lab_gap": round(float(np.mean(gaps)), 2),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "reports" / "bench.json"))
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args(argv)
    out = Path(args.out)
    report = json.loads(out.read_text()) if out.is_file() else {}
    results = bench_palette(args.repeats)
    report.update(results)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    for key, value in results.items():
        print(f"{key:50s} {value}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
