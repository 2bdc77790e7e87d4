"""Build the per-platform extension zips: dist/furniture_colorizer-<version>-<platform>.zip.

    .venv/bin/python -m dev.release                         # all four platforms
    .venv/bin/python -m dev.release --platforms linux-x64   # just one

Blender ships numpy; everything else the extension imports comes as wheels in
the zip, which Blender installs into its extensions' site-packages when the
zip is installed, taking the wheels that match its own Python. Blender 4.5-5.0
run CPython 3.11, Blender 5.1 and later CPython 3.13, so the zip carries both.
The steps:

1. Wheels. For each platform and each of those Pythons, `pip download`
   (binary only, no dependency resolution; no Python 3.13 needed here) of
   scipy, scikit-learn, xatlas and opencv-python-headless, then of what their
   wheels require at run time besides numpy (joblib, threadpoolctl, narwhals,
   cloudpickle), into .cache/wheels/<platform>/; a wheel already there that
   fits is not downloaded again (pure-Python and abi3 wheels serve both
   Pythons). The version is the one pinned in requirements.txt, or for what
   it does not pin the one installed in .venv, which the tests ran with.
   Where a platform has no wheel of it, the newest older version that has
   one is taken and said so. On macOS, the wheel that runs on the oldest macOS.
2. Checks. Every requirement of every wheel is met by the bundled versions
   and by the numpy the Blender versions of that Python ship.
3. Staging. The source tree is copied to .cache/package-src/ with the wheels
   in its wheels/ folder, and the staged manifest gets the `platforms`,
   `wheels` and `blender_version_max` keys. The repository's manifest lists
   no wheels on purpose: the wheels never sit in the checkout, and a manifest
   naming missing files would break `make zip` and `blender_ext validate .`.
4. Build. Blender's own extension tool builds the staged tree with
   --split-platforms: one zip per platform holding only that platform's
   wheels (and the pure-Python ones).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from dataclasses import dataclass
from email.parser import Parser as MetadataParser
from pathlib import Path

from packaging.requirements import Requirement
from packaging.tags import compatible_tags, cpython_tags
from packaging.utils import canonicalize_name, parse_wheel_filename
from packaging.version import Version

from dev import files
from dev.args import Parser
from dev.paths import CACHE, ROOT

MANIFEST = "blender_manifest.toml"

# What the extension imports (distribution names); their run-time dependencies
# are found from the wheels. OpenCV is only for "Colorize from Photo" (GrabCut
# finds the object's mask), which fails without it.
NEEDED = ("scipy", "scikit-learn", "xatlas", "opencv-python-headless")


@dataclass(frozen=True)
class BlenderPython:
    """The CPython a range of Blender versions runs, and the numpy it ships (not bundled)."""

    version: tuple  # (3, 11)
    full_version: str  # for the wheels' environment markers
    numpy: str  # what the wheels' numpy requirements are checked against
    blenders: str  # for messages

    @property
    def abi(self) -> str:
        return f"cp{self.version[0]}{self.version[1]}"

    @property
    def dotted(self) -> str:
        return f"{self.version[0]}.{self.version[1]}"


PYTHONS = (
    BlenderPython((3, 11), "3.11.9", "1.26.4", "Blender 4.5-5.0"),
    # bpy 5.1.2 and later on PyPI require numpy>=2.2,<3 (5.1.0's metadata still said <2, which cannot
    # install on 3.13): the lowest numpy a Blender of this Python can have.
    BlenderPython((3, 13), "3.13.1", "2.2.0", "Blender 5.1+"),
)
# Blender 4.5 LTS is the last Blender for Intel Macs, so no Blender there runs Python 3.13.
PYTHONS_OF = {"macos-x64": tuple(p for p in PYTHONS if p.version == (3, 11))}
# Exclusive: up to 5.2 LTS, the newest Blender the tests run (`make test-bpy52`); a later one may
# move to another Python, for which the zip would hold no wheels.
BLENDER_VERSION_MAX = "5.3.0"

_MANYLINUX = [f"manylinux_2_{minor}_x86_64" for minor in range(17, 29)]
# Per Blender platform, the `pip download` tries, each as its --platform tags.
# pip prefers the tags in the order given, and a macOS tag also admits wheels
# for older macOS, so trying the macOS versions in rising order finds the
# wheel that runs on the oldest one. Blender 4.2 needs glibc 2.28 and macOS 11.2.
PLATFORMS = {
    "linux-x64": [_MANYLINUX],
    "windows-x64": [["win_amd64"]],
    "macos-arm64": [[f"macosx_{major}_0_arm64"] for major in range(11, 16)],
    "macos-x64": [[f"macosx_{major}_0_x86_64"] for major in range(11, 16)],
}

# Environment markers of Blender's Python on each platform, for the wheels' requirements.
MARKERS = {
    "linux-x64": {"sys_platform": "linux", "platform_system": "Linux", "platform_machine": "x86_64"},
    "windows-x64": {"sys_platform": "win32", "platform_system": "Windows", "platform_machine": "AMD64"},
    "macos-arm64": {"sys_platform": "darwin", "platform_system": "Darwin", "platform_machine": "arm64"},
    "macos-x64": {"sys_platform": "darwin", "platform_system": "Darwin", "platform_machine": "x86_64"},
}

_SAVED = re.compile(r"(?:Saved|File was already downloaded) (\S+\.whl)")


def wanted_version(name: str, pins: dict[str, str]) -> str:
    try:
        return pins.get(name) or importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        raise SystemExit(f"{name} is neither pinned in requirements.txt nor installed in .venv (make setup)")


def requirement_pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        requirement = line.partition("#")[0].strip()
        if "==" in requirement:
            name, _, version = requirement.partition("==")
            pins[canonicalize_name(name)] = version.strip()
    return pins


def supported_tags(python: BlenderPython, platform: str) -> set:
    """The wheel tags that Blender's Python on `platform` accepts, as pip would compute them."""
    platforms = [tag for tags in PLATFORMS[platform] for tag in tags]
    return (set(cpython_tags(python.version, [python.abi], platforms))
            | set(compatible_tags(python.version, python.abi, platforms)))


def cached_wheel(folder: Path, name: str, version: str, tags: set) -> Path | None:
    for wheel in sorted(folder.glob("*.whl")):
        wheel_name, wheel_version, _, wheel_tags = parse_wheel_filename(wheel.name)
        if wheel_name == name and wheel_version == Version(version) and wheel_tags & tags:
            return wheel
    return None


def pip_download(spec: str, python: BlenderPython, tags: list[str], folder: Path) -> Path | None:
    command = [sys.executable, "-m", "pip", "download", "--only-binary=:all:", "--no-deps",
               "--python-version", python.dotted, "--implementation", "cp", "--abi", python.abi,
               *[arg for tag in tags for arg in ("--platform", tag)], "--dest", str(folder), spec]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        # Only a missing wheel moves on to the next try: a network error must
        # not quietly turn into an older version.
        if "No matching distribution found" in result.stderr:
            return None
        raise SystemExit(f"pip download {spec} failed (is PyPI reachable?):\n{result.stderr[-2000:]}")
    saved = _SAVED.findall(result.stdout)
    if not saved:
        raise SystemExit(f"pip downloaded {spec} but did not say where:\n{result.stdout}")
    return Path(saved[-1])


def fetch(platform: str, python: BlenderPython, name: str, version: str, folder: Path) -> Path:
    """The wheel of `name` for `platform` and `python`: the pinned version, else the newest older one."""
    if (wheel := cached_wheel(folder, name, version, supported_tags(python, platform))) is not None:
        return wheel
    for spec in (f"{name}=={version}", f"{name}<={version}"):
        for tags in PLATFORMS[platform]:
            if (wheel := pip_download(spec, python, tags, folder)) is not None:
                return wheel
    raise SystemExit(f"no {python.abi} wheel of {name}<={version} for {platform}")


def run_time_requirements(wheel: Path, platform: str, python: BlenderPython) -> list[Requirement]:
    with zipfile.ZipFile(wheel) as archive:
        metadata_name = next(n for n in archive.namelist() if n.endswith(".dist-info/METADATA"))
        metadata = MetadataParser().parsestr(archive.read(metadata_name).decode("utf-8"))
    # No extra: those are optional features (tests, docs) the add-on does not use.
    environment = {"python_version": python.dotted, "python_full_version": python.full_version,
                   "implementation_name": "cpython",
                   "platform_python_implementation": "CPython", "os_name": "nt" if platform == "windows-x64"
                   else "posix", "extra": "", **MARKERS[platform]}
    requirements = [Requirement(line) for line in metadata.get_all("Requires-Dist") or []]
    return [r for r in requirements if r.marker is None or r.marker.evaluate(environment)]


def python_wheels(platform: str, python: BlenderPython, pins: dict, folder: Path) -> list[Path]:
    """The wheels of NEEDED and of everything they need beyond numpy, for one platform and Python."""
    wheels, requirements = {}, []
    queue = [canonicalize_name(name) for name in NEEDED]
    while queue:
        name = queue.pop(0)
        if name in wheels:
            continue
        version = wanted_version(name, pins)
        wheels[name] = wheel = fetch(platform, python, name, version, folder)
        got = str(parse_wheel_filename(wheel.name)[1])
        if Version(got) != Version(version):
            print(f"  {platform} {python.abi}: {name} {version} has no wheel here, bundling {got} instead")
        for requirement in run_time_requirements(wheel, platform, python):
            requirements.append((wheel.name, requirement))
            if canonicalize_name(requirement.name) != "numpy":
                queue.append(canonicalize_name(requirement.name))
    # Each wheel was taken without its dependencies: check they fit together and with Blender's numpy.
    have = {name: parse_wheel_filename(w.name)[1] for name, w in wheels.items()}
    have["numpy"] = Version(python.numpy)
    for wheel_name, requirement in requirements:
        if not requirement.specifier.contains(have[canonicalize_name(requirement.name)], prereleases=True):
            raise SystemExit(f"{wheel_name} needs {requirement}, but {python.blenders} would have "
                             f"{requirement.name} {have[canonicalize_name(requirement.name)]}")
    return list(wheels.values())


def collect_wheels(platforms: list[str], cache: Path) -> dict[str, list[Path]]:
    """Per platform, the wheels for every Python a Blender there runs (one file once, where a wheel serves several)."""
    pins = requirement_pins()
    chosen = {}
    for platform in platforms:
        folder = cache / platform
        folder.mkdir(parents=True, exist_ok=True)
        wheels = {w.name: w for python in PYTHONS_OF.get(platform, PYTHONS)
                  for w in python_wheels(platform, python, pins, folder)}
        chosen[platform] = list(wheels.values())
    return chosen


def ignore_dev_folders(folder: str, names: list[str]) -> set[str]:
    # Only what is big or generated; the manifest's [build] exclusions decide
    # what goes in the zip, as they do for `make zip`.
    skip = {"__pycache__"}
    if Path(folder) == ROOT:
        skip |= {".git", ".cache", ".pytest_cache", "dist", "out", "wheels"}
        skip |= {name for name in names if name.startswith(".venv")}  # every virtual environment
    return skip.intersection(names)


def stage(stage_dir: Path, chosen: dict[str, list[Path]]) -> None:
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    shutil.copytree(ROOT, stage_dir, ignore=ignore_dev_folders)
    (stage_dir / "wheels").mkdir()
    wheels = {}
    for platform_wheels in chosen.values():
        for wheel in platform_wheels:
            wheels.setdefault(wheel.name, wheel)  # pure-Python wheels serve every platform once
    for filename, wheel in sorted(wheels.items()):
        target = stage_dir / "wheels" / filename
        try:
            os.link(wheel, target)  # the wheels are big; .cache is on one file system
        except OSError:
            shutil.copy2(wheel, target)

    manifest = (ROOT / MANIFEST).read_text()
    already = {"platforms", "wheels", "blender_version_max"} & tomllib.loads(manifest).keys()
    if already:
        raise SystemExit(f"{MANIFEST} sets {sorted(already)}; this script writes those for the package")
    generated = "\n".join([
        "# Written by dev/release.py into the staged copy only.",
        f'blender_version_max = "{BLENDER_VERSION_MAX}"',
        "platforms = [" + ", ".join(f'"{p}"' for p in chosen) + "]",
        "wheels = [",
        *[f'  "./wheels/{filename}",' for filename in sorted(wheels)],
        "]",
        "",
        "",
    ])
    # Top-level keys must come before the first [table].
    first_table = re.search(r"^\[", manifest, flags=re.MULTILINE)
    at = first_table.start() if first_table else len(manifest)
    files.write_text(stage_dir / MANIFEST, manifest[:at] + generated + manifest[at:])


def blender_ext() -> Path:
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("the bpy module is not installed (make setup)")
    bpy_dir = Path(next(iter(spec.submodule_search_locations)))
    tools = sorted(bpy_dir.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not tools:
        raise SystemExit(f"no blender_ext.py under {bpy_dir}")
    return tools[-1]


def build(stage_dir: Path, dist: Path, platforms: list[str]) -> list[Path]:
    dist.mkdir(parents=True, exist_ok=True)
    result = subprocess.run([sys.executable, str(blender_ext()), "build", "--split-platforms",
                             "--source-dir", str(stage_dir), "--output-dir", str(dist)],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"blender_ext build failed:\n{result.stdout}{result.stderr}")
    manifest = tomllib.loads((ROOT / MANIFEST).read_text())
    stem = f"{manifest['id']}-{manifest['version']}"
    return [dist / f"{stem}-{platform.replace('-', '_')}.zip" for platform in platforms]


def main(argv=None) -> list[Path]:
    parser = Parser(description=__doc__.partition("\n")[0])
    parser.add_argument("--platforms", nargs="+", choices=list(PLATFORMS), default=list(PLATFORMS))
    parser.add_argument("--dist", type=Path, default=ROOT / "dist", help="where the zips go")
    parser.add_argument("--wheels", type=Path, default=CACHE / "wheels", help="the wheel cache")
    parser.add_argument("--stage", type=Path, default=CACHE / "package-src",
                        help="the staged source tree (replaced on every run)")
    args = parser.parse_args(argv)

    chosen = collect_wheels(args.platforms, args.wheels)
    for platform, wheels in chosen.items():
        print(f"{platform}: " + ", ".join(w.name for w in wheels))
    stage(args.stage, chosen)
    zips = build(args.stage, args.dist, args.platforms)
    for path in zips:
        print(f"{path}: {path.stat().st_size / 1e6:.1f} MB")
    return zips


if __name__ == "__main__":
    main()
