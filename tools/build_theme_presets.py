"""Write database/themes/presets.json: ~100 five-colour preset themes for "Recommend Scheme".

    .venv/bin/python tools/build_theme_presets.py [--source /work/shared/data/palettes] [--count 100]

The themes are the first `count` distinct, valid five-colour palettes of
nice-color-palettes 4.0.0 (the top COLOURlovers palettes, in their order;
MIT, Copyright (c) 2016 Jam3): its licence text is copied into
database/themes/ATTRIBUTION.md. The Adobe Color themes beside it are their
authors' property and are not used.
"""

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = Path("/work/shared/data/palettes")
PALETTES = "nice_color_palettes_1000.json"
LICENCE = "nice_color_palettes_LICENSE.md"
HEX = re.compile(r"^#[0-9a-fA-F]{6}$")


def build(source: Path, out: Path, count: int) -> dict:
    palettes = json.loads((source / PALETTES).read_text(encoding="utf-8"))
    licence = (source / LICENCE).read_text(encoding="utf-8").strip()
    themes, seen = [], set()
    for rank, colors in enumerate(palettes):
        if not (isinstance(colors, list) and len(colors) == 5 and all(isinstance(c, str) and HEX.match(c)
                                                                        for c in colors)):
            continue
        colors = [c.upper() for c in colors]
        if tuple(colors) in seen:
            continue
        seen.add(tuple(colors))
        themes.append({"id": f"ncp-{rank + 1:03d}", "name": f"Palette {rank + 1}", "colors": colors})
        if len(themes) == count:
            break
    data = {
        "schema": "furniture_colorizer.theme_presets",
        "schema_version": 1,
        "built_by": "tools/build_theme_presets.py",
        "source": "nice-color-palettes 4.0.0 (npm), top COLOURlovers palettes; MIT, Copyright (c) 2016 Jam3",
        "themes": themes,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "presets.json").write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    (out / "ATTRIBUTION.md").write_text(
        "# Attribution: preset themes\n\n"
        "`presets.json` holds the first {n} distinct five-colour palettes of the npm package\n"
        "nice-color-palettes 4.0.0 (the most popular COLOURlovers palettes, in their order),\n"
        "written by tools/build_theme_presets.py. Theme `ncp-N` is palette N of\n"
        "`nice-color-palettes/1000.json`. Its licence:\n\n{lic}\n".format(n=len(themes), lic=licence),
        encoding="utf-8")
    return data


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", default=str(SOURCE))
    parser.add_argument("--out", default=str(ROOT / "database" / "themes"))
    parser.add_argument("--count", type=int, default=100)
    args = parser.parse_args(argv)
    data = build(Path(args.source), Path(args.out), args.count)
    print(f"wrote {len(data['themes'])} themes to {Path(args.out) / 'presets.json'}")


if __name__ == "__main__":
    sys.exit(main())
