"""fcol_segment: segment an OBJ furniture model into its parts, without Blender.

    blender -b -c fcol_segment MODEL.obj --category chair [--image-object ID] [--unit U] [--up y|z] [--json]
    python cli/run.py fcol_segment MODEL.obj --category chair ...

Prints every face's label on its own line of stdout, in the OBJ's face
order (a part role; with --image-object the image part, its roles joined by
"+"), and a summary on stderr: the unit and up axis assumed (guessed from
the category's usual size unless given) and the connected components with
their labels and confidence (a mesh that is one piece, or whose largest
component holds most of the area, has that piece split by per-face labels:
its pieces are listed as components). --json prints all of it as one JSON object.
Exit status 2 with one "error:" line for a file or a request that cannot be served.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import args as cli_args
from .output import run_command

BUNDLED = Path(__file__).resolve().parents[1] / "database"


def parser():
    p = cli_args.Parser(prog="fcol_segment", description=__doc__.split("\n\n")[0])
    p.add_argument("model", type=Path)
    p.add_argument("--category", required=True, type=cli_args.furniture_category)
    p.add_argument("--image-object")
    p.add_argument("--unit", choices=("cm", "m", "mm", "inch"), help="the file's unit (default: guessed)")
    p.add_argument("--up", choices=("y", "z"), help="the file's up axis (default: guessed)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--database", type=Path, default=BUNDLED,
                   help="its segmentation/ has the classifiers, its face_labels/ those for single-piece meshes")
    return p


def z_up_metres(vertices: np.ndarray, guess) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64) * guess.scale
    if guess.up == "z":
        return v
    x, y, z = v.T
    return np.stack([x, -z, y], axis=1)


def run(args) -> dict:
    from ..core import obj as objreader
    from ..core import roles, single_piece
    from ..core import segmentation as seg
    from ..core.face_labels import FaceLabelError
    from ..core import units
    from ..core.database import Database
    from ..core.errors import ColorizerError

    if not args.model.is_file():
        raise ColorizerError(f"no such file: {args.model}")
    try:
        mesh = objreader.read_obj(args.model)
    except (OSError, ValueError) as exc:
        raise ColorizerError(f"{args.model.name} is not a readable OBJ file: {exc}") from None
    if len(mesh.triangles) == 0:
        raise ColorizerError(f"{args.model.name} holds no faces")
    try:
        guess = units.guess(mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0), args.category,
                            unit=args.unit, up=args.up)
    except ValueError as exc:
        raise ColorizerError(f"{args.model.name}: {exc}") from None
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
    result = seg.segment(z_up_metres(mesh.vertices, guess), mesh.triangles, args.category, classifiers, parts=parts,
                         face_classifiers=faces)
    component_labels = result.component_labels()
    face_labels = [None] * mesh.n_faces
    for triangle in range(len(mesh.triangles) - 1, -1, -1):  # the first triangle of a face wins
        face_labels[mesh.tri_face[triangle]] = component_labels[result.tri_component[triangle]]
    triangles = np.bincount(result.tri_component, minlength=len(component_labels))
    return {
        "model": str(args.model), "category": args.category, "units": guess.as_json(),
        "image_object": image_object.id if image_object else None,
        "parts": ["+".join(p) for p in result.parts] if result.parts else None,
        "note": result.note, "faces": face_labels,
        "components": [
            {"component": c, "triangles": int(triangles[c]), "area": round(float(result.component_area[c]), 6),
             "role": result.roles[result.component_role[c]], "label": component_labels[c],
             "confidence": round(float(result.confidence[c]), 3)}
            for c in range(len(component_labels))
        ],
    }


def print_text(out: dict) -> None:
    """A label per face on stdout, in the file's face order; the components on stderr."""
    sys.stdout.write("".join(f"{label}\n" for label in out["faces"]))
    sys.stdout.flush()
    print(f"{out['model']}: {len(out['faces'])} faces, {len(out['components'])} components ({out['note']}); "
          f"read as {out['units']['reason']}", file=sys.stderr)
    for c in out["components"]:
        print(f"  component {c['component']:4d}  {c['triangles']:6d} triangles  {c['label']:24s} "
              f"{c['confidence']:.2f}", file=sys.stderr)


def main(argv) -> int:
    """The command: argv is what follows `fcol_segment` on the command line (no Blender needed)."""
    return run_command(parser().parse_args, run, print_text, argv, quiet_blender=False)
