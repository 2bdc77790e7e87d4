"""fcol_segment: segment a furniture model (OBJ, glTF or FBX) into its parts.

    blender -b -c fcol_segment MODEL --category chair [--image-object ID] [--unit U] [--up AXIS] [--front AXIS] [--json]
    python cli/run.py fcol_segment MODEL --category chair ...

MODEL is what `fcol_colorize --model` reads: an OBJ (read directly with its
MTL, no Blender needed) or a .glb, .gltf or .fbx (read through Blender's
importers, so those need Blender's Python or the bpy module).

Prints every face's label on its own line of stdout, in the file's face
order (a part role; with --image-object the image part, its roles joined by
"+"), and a summary on stderr: the unit and up axis assumed (guessed from
the category's usual size unless given), the connected components with
their labels and confidence (a mesh that is one piece, or whose largest
component holds most of the area, has that piece split by per-face labels:
its pieces are listed as components), and what the file's materials told
of each (core/evidence.py: a transparent or glass material is the role
glass). --json prints all of it as one JSON object. Exit status 2 with one
"error:" line for a file or a request that cannot be served (an --up and
--front along one axis too); the unit, up axis and front assumed are in the
summary's first line and the JSON's "units" and "orientation" (--up and
--front name the file's axes, as for fcol_colorize --model); a .mtl or a
texture the file names but that is not there is a note, and the materials
it would have defined say nothing.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from . import args as cli_args
from .output import run_command

BUNDLED = Path(__file__).resolve().parents[1] / "database"
BLENDER_SUFFIXES = (".glb", ".gltf", ".fbx")


def parser():
    p = cli_args.Parser(prog="fcol_segment", description=__doc__.split("\n\n")[0])
    p.add_argument("model", type=Path)
    p.add_argument("--category", required=True, type=cli_args.furniture_category)
    p.add_argument("--image-object")
    p.add_argument("--unit", choices=("cm", "m", "mm", "inch"), help="the file's unit (default: guessed)")
    cli_args.add_orientation_options(p)
    p.add_argument("--json", action="store_true")
    p.add_argument("--database", type=Path, default=BUNDLED,
                   help="its segmentation/ has the classifiers, its face_labels/ those for single-piece meshes")
    return p


def z_up_metres(vertices: np.ndarray, guess, pose) -> np.ndarray:
    """The file's vertices in metres, turned to Z up, facing -Y."""
    from ..core import orientation

    return orientation.upright(np.asarray(vertices, dtype=np.float64) * guess.scale, pose)


def read_obj(args):
    """(vertices Z-up in metres, triangles, file face of each triangle, face count, unit guess, evidence, pose)."""
    from ..core import evidence as model_evidence
    from ..core import obj as objreader
    from ..core import orientation
    from ..core.errors import ColorizerError

    try:
        mesh = objreader.read_obj(args.model)
    except (OSError, ValueError) as exc:
        raise ColorizerError(f"{args.model.name} is not a readable OBJ file: {exc}") from None
    if len(mesh.triangles) == 0:
        raise ColorizerError(f"{args.model.name} holds no faces")
    if mesh.mtl_errors:
        raise ColorizerError(f"{args.model.name}: {mesh.mtl_errors[0]}")
    try:
        pose, guess = orientation.read_pose(mesh.vertices, mesh.triangles, args.category, unit=args.unit,
                                            up=args.up, front=args.front, convention=orientation.OBJ_CONVENTION)
    except ColorizerError as exc:
        raise ColorizerError(f"{args.model.name}: {exc}") from None
    reader = pixel_reader() if any(m.texture for m in mesh.materials) else None
    evidence = model_evidence.from_obj(mesh, args.model.parent, reader)
    return (z_up_metres(mesh.vertices, guess, pose), mesh.triangles, mesh.tri_face, mesh.n_faces, guess, evidence,
            pose)


def pixel_reader():
    """Blender's image loader where this Python has it (textures' palettes and kinds), else None."""
    try:
        from ..bridge import images
    except ImportError:
        return None

    def read(path):
        from .output import stdout_to_stderr

        with stdout_to_stderr():
            return images.read_pixels(path)

    return read


def read_with_blender(args):
    """read_obj's arrays for a glTF or FBX file, imported as `fcol_colorize --model` imports it."""
    from ..core.errors import ColorizerError

    try:
        import bpy  # noqa: F401
    except ImportError:
        raise ColorizerError(f"{args.model.name}: fcol_segment reads {args.model.suffix} files through Blender's "
                             "importers, and this Python has no bpy module: run `blender -b -c fcol_segment ...` "
                             "or install bpy (OBJ files need neither)") from None
    from ..bridge import evidence as bridge_evidence
    from ..bridge import segment as bridge_segment
    from . import scene

    with registered_extension():
        loaded = scene.load(args.model, category=args.category, unit=args.unit, up=args.up, front=args.front)
        obj = loaded.objects[0]
        vertices, triangles, tri_polygon = bridge_segment.triangles_of(obj)
        vertices = vertices + np.asarray(obj.matrix_world.translation)  # standing on the ground, as colorized
        evidence = bridge_evidence.object_evidence(obj, tri_polygon)
        return (vertices, triangles, tri_polygon.copy(), len(obj.data.polygons), loaded.units, evidence,
                loaded.orientation)


@contextmanager
def registered_extension():
    """The extension registered while Blender imports (its object properties take the category), as found after."""
    import importlib

    import bpy

    if hasattr(bpy.types.Object, "fcol"):  # the enabled extension, or a caller that registered it
        yield
        return
    package = importlib.import_module(__package__.rsplit(".", 1)[0])
    package.register()
    try:
        yield
    finally:
        package.unregister()


def run(args) -> dict:
    from ..core import roles, single_piece
    from ..core import segmentation as seg
    from ..core.face_labels import FaceLabelError
    from ..core.database import Database
    from ..core.errors import ColorizerError

    if not args.model.is_file():
        raise ColorizerError(f"no such file: {args.model}")
    suffix = args.model.suffix.lower()
    if suffix == ".obj":
        vertices, triangles, tri_face, n_faces, guess, evidence, pose = read_obj(args)
    elif suffix in BLENDER_SUFFIXES:
        vertices, triangles, tri_face, n_faces, guess, evidence, pose = read_with_blender(args)
    else:
        raise ColorizerError(f"{args.model.name} is not a model file fcol_segment reads "
                             f"(.obj, {', '.join(BLENDER_SUFFIXES)})")
    parts, image_object = None, None
    if args.image_object:
        image_object = Database.load(args.database).image_objects.get(args.image_object)
        if image_object is None:
            raise ColorizerError(f"no image object {args.image_object!r} in {args.database}")
        if image_object.category != args.category:
            raise ColorizerError(f"image object {image_object.id} is a {image_object.category}, not a {args.category}")
        parts = [p.roles for p in image_object.parts]
    try:
        classifiers = seg.ClassifierSet.load(args.database / "segmentation")
    except seg.SegmentationError as exc:
        print(f"warning: {exc}; every component takes the category's first role", file=sys.stderr)
        classifiers = None
    try:
        faces = single_piece.FaceClassifierSet.load(args.database / "face_labels", seg.feature_digest(),
                                                    lambda c: roles.category(c).roles)
    except FaceLabelError as exc:
        print(f"warning: {exc}; a single-piece mesh gets one part", file=sys.stderr)
        faces = None
    result = seg.segment(vertices, triangles, args.category, classifiers, parts=parts,
                         face_classifiers=faces, evidence=evidence)
    component_labels = result.component_labels()
    face_labels = [None] * n_faces
    for triangle in range(len(triangles) - 1, -1, -1):  # the first triangle of a face wins
        face_labels[tri_face[triangle]] = component_labels[result.tri_component[triangle]]
    triangle_counts = np.bincount(result.tri_component, minlength=len(component_labels))
    return {
        "model": str(args.model), "category": args.category, "units": guess.as_json(),
        "orientation": pose.as_json(),
        "image_object": image_object.id if image_object else None,
        "parts": ["+".join(p) for p in result.parts] if result.parts else None,
        "note": result.note, "faces": face_labels,
        # The textures' palettes (K-means, with scikit-learn's import) only where they are printed.
        "evidence": {**evidence.as_json(palette=args.json), "used": result.evidence is not None},
        "components": [
            {"component": c, "triangles": int(triangle_counts[c]), "area": round(float(result.component_area[c]), 6),
             "role": result.roles[result.component_role[c]], "label": component_labels[c],
             "confidence": round(float(result.confidence[c]), 3), **component_evidence(result, c)}
            for c in range(len(component_labels))
        ],
    }


def component_evidence(result, c: int) -> dict:
    """What the file's materials said of component c: its material, class and the evidence used."""
    found = result.evidence
    if found is None:
        return {"material": None, "material_class": None, "evidence": []}
    used = list(found.used[c])
    if result.glass is not None and result.glass[c]:
        used.append("role glass from the material")
    return {"material": found.names[c], "material_class": found.material_class[c], "evidence": used}


def print_text(out: dict) -> None:
    """A label per face on stdout, in the file's face order; the components on stderr."""
    sys.stdout.write("".join(f"{label}\n" for label in out["faces"]))
    sys.stdout.flush()
    print(f"{out['model']}: {len(out['faces'])} faces, {len(out['components'])} components ({out['note']}); "
          f"read as {out['units']['reason']}", file=sys.stderr)
    for note in out["evidence"]["notes"]:
        print(f"note: {note}", file=sys.stderr)
    if not out["evidence"]["used"]:
        print("evidence: none (the file's materials name nothing, are opaque and untextured)", file=sys.stderr)
    for c in out["components"]:
        said = f"  [{'; '.join(c['evidence'])}]" if c["evidence"] else ""
        print(f"  component {c['component']:4d}  {c['triangles']:6d} triangles  {c['label']:24s} "
              f"{c['confidence']:.2f}{said}", file=sys.stderr)


def main(argv) -> int:
    """The command: argv is what follows `fcol_segment` on the command line (an OBJ needs no Blender)."""
    return run_command(parser().parse_args, run, print_text, argv, quiet_blender=False)
