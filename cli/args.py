"""Command-line arguments shared by the headless commands: one parser, one way to fail, typed values.

A bad argument is one "error: ..." line on stderr and exit status 2, from
argparse's own checks and from the value types below alike, so a script
calling a command can tell a refused request (2) from a failed one (1).
"""

from __future__ import annotations

import argparse
import sys

from ..core import roles

# Exit statuses of every command.
OK, FAILED, REFUSED = 0, 1, 2


def script_args(argv) -> list:
    """The arguments after `--` (`blender -b --python X.py -- ARGS`), else all but the program name."""
    argv = list(argv)
    return argv[argv.index("--") + 1:] if "--" in argv else argv[1:]


class Refused(SystemExit):
    """A bad command line: exit status 2, with the message for a JSON error."""

    def __init__(self, message: str):
        super().__init__(REFUSED)
        self.message = message


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one 'error:' line (no usage block: --help has it) and exit 2."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def parse_known_args(self, args=None, namespace=None):
        return super().parse_known_args(joined_axes(sys.argv[1:] if args is None else args), namespace)

    def error(self, message):
        message = f"{message} (see {self.prog} --help)"
        print(f"error: {message}", file=sys.stderr)
        raise Refused(message)


def furniture_category(value: str) -> str:
    """A furniture category: walls and floors are room surfaces, retextured by theme, never by an image."""
    if value in roles.BY_NAME and roles.BY_NAME[value].surface:
        raise argparse.ArgumentTypeError(
            f"{value!r} is a room surface, not furniture: walls and floors are not colorized by an image "
            "(retexture them by a theme in the panel)")
    if value not in roles.FURNITURE:
        raise argparse.ArgumentTypeError(f"unknown category {value!r} (one of {', '.join(roles.FURNITURE)})")
    return value


def whole_number(minimum: int):
    """An int type of at least `minimum`, with the bound in its message."""
    def parse(value: str) -> int:
        try:
            number = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{value!r} is not a whole number") from None
        if number < minimum:
            raise argparse.ArgumentTypeError(f"{number} is less than {minimum}")
        return number

    parse.__name__ = f"whole number of at least {minimum}"
    return parse


positive = whole_number(1)
non_negative = whole_number(0)


def axis(value: str) -> str:
    """A model file's axis: +x, -x, +y, -y, +z or -z (x, y, z mean +x, +y, +z)."""
    from ..core import orientation

    try:
        return orientation.parse_axis(value, "")
    except orientation.OrientationError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("unknown  axis", "unknown axis")) from None


AXIS_OPTIONS = ("--up", "--front")


def joined_axes(argv) -> list:
    """`--front -z` as `--front=-z`: argparse would read a value that starts with "-" as an option."""
    argv, out, k = [str(a) for a in argv], [], 0
    while k < len(argv):
        if argv[k] in AXIS_OPTIONS and k + 1 < len(argv) and argv[k + 1].lower() in ("-x", "-y", "-z"):
            out.append(f"{argv[k]}={argv[k + 1]}")
            k += 2
        else:
            out.append(argv[k])
            k += 1
    return out


def add_orientation_options(parser) -> None:
    """--up and --front: which of the model file's axes points up and which way it faces (default: found)."""
    parser.add_argument("--up", type=axis, help="the model file's up axis, +x .. -z (default: found from "
                        "the shape and the category's usual size)")
    parser.add_argument("--front", type=axis, help="the model file's axis its front faces along, +x .. -z, at "
                        "right angles to the up axis (default: found from the shape)")


def add_photo_options(parser) -> None:
    """--confirm (--use-anyway) and --box X Y W H: the photo options the panel has (Use Anyway, Box)."""
    parser.add_argument("--confirm", "--use-anyway", action="store_true",
                        help="with a photo, colorize even when the outline fits the photo's object poorly")
    parser.add_argument("--box", type=non_negative, nargs=4, metavar=("X", "Y", "W", "H"),
                        help="with a photo, where the object is: left, top, width and height in its pixels, "
                             "from its top left corner (as the panel's Box)")


def check_box_size(parser, args) -> None:
    if args.box and not all(args.box[2:]):
        parser.error("--box: the width and height must be at least 1")


def add_render_options(parser, *, resolution=(320, 320)) -> None:
    parser.add_argument("--engine", choices=("CYCLES", "EEVEE"), default="CYCLES")
    parser.add_argument("--resolution", type=positive, nargs=2, default=tuple(resolution), metavar=("W", "H"))
    parser.add_argument("--render-samples", type=positive, default=16)


def add_choice_options(parser) -> None:
    """The options of every colorizing action (app.Options): the swatch pick and the colour space."""
    from ..app.options import SPACES
    from ..core.palette import DEFAULT_SPACE

    parser.add_argument("--seed", type=non_negative, default=0, help="of the random pick and of the sampler")
    parser.add_argument("--random", action="store_true", help="a seeded random swatch among the top 10 per part")
    parser.add_argument("--color-space", choices=SPACES, default=DEFAULT_SPACE, help="of palette distances")
    parser.add_argument("--database", default="", help="a database folder (default: the bundled one)")
    parser.add_argument("--library", default="", help="a texture library folder (default: the bundled one)")


def options_from(args, **more):
    """The app's Options of the parsed choice options."""
    from ..app.options import Options

    return Options(randomize=args.random, seed=args.seed, color_space=args.color_space,
                   database_path=args.database, library_path=args.library, scheme_seed=args.seed, **more)
