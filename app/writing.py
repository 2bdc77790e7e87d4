"""The write phase every action shares: after planning and checking, before and after the writes."""

from __future__ import annotations

from contextlib import contextmanager

from ..bridge import materials


def swatches_of(plans) -> list:
    """Every library swatch the object plans will put on a part."""
    return [p.match.swatch for plan in plans for p in plan.plans if p.match is not None]


def mapping_notices(objects) -> list:
    """A notice naming the written objects whose swatches are box-projected rather than read through an
    unwrapped UV map (bridge/uv.BOX), and why; none when every one has its FCOL_UV map."""
    from ..bridge import uv
    from . import result

    boxed = [o for o in objects if materials.wears_box_mapped(o)]
    if not boxed:
        return []
    text = "; ".join(f"{o.name}: {uv.box_reason(o)}" for o in boxed)
    return [result.Notice(result.BOX_MAPPED, f"swatches box-projected in object space, not unwrapped ({text})",
                          tuple(o.name for o in boxed))]


def check_swatches(swatches) -> None:
    """Load every swatch image before anything is written; raises ColorizerError naming a missing one."""
    materials.check_swatches(swatches)


@contextmanager
def writing(objects, *, own_meshes: bool = True):
    """Object Mode while writing (back to the user's mode after), unused swatch materials purged after.

    own_meshes: an object whose mesh other objects share gets its own copy first, so only it changes.
    """
    from ..bridge import modes

    with modes.object_mode(objects):
        if own_meshes:
            for obj in objects:
                materials.prepare_for_write(obj)
        yield
    materials.purge_unused_swatch_materials()
