"""Retexture by theme, guess the slots' material categories again, restore the original materials."""

from __future__ import annotations

import time

import numpy as np

from ..bridge import library, materials, mesh, slots
from ..core import retexture as core_retexture
from ..core.blas import one_thread_while
from . import result, scope, writing
from .options import Options, theme_rgb
from .result import Notice, Result


def _original_material(obj, index):
    """The material a slot had before any retexture, which is what groups slots."""
    state = obj.fcol
    if state.has_originals and index < len(state.originals):
        return state.originals[index].material
    if index < len(obj.material_slots):
        return obj.material_slots[index].material
    return None


def _slot_groups(objects):
    """Slot groups keyed by (original material, category), with their world areas."""
    areas, members, colors = {}, {}, {}
    for obj in objects:
        entries = slots.sync_slots(obj)
        slot_areas = mesh.slot_areas(obj)
        for index, entry in enumerate(entries):
            original = _original_material(obj, index)
            # Slots without a material are alike only within their object.
            key = (original.name if original else f"{obj.name}#{index}", entry.category)
            areas[key] = areas.get(key, 0.0) + float(slot_areas[index])
            members.setdefault(key, []).append((obj, index))
            if key not in colors:
                colors[key] = slots.slot_color(original)
    groups = [core_retexture.SlotGroup(k, k[1], a, colors[k]) for k, a in areas.items()]
    return groups, members


@one_thread_while
def retexture(objects, theme, options: Options) -> Result:
    """Every material slot of the objects takes the swatch of its category nearest a theme colour."""
    start = time.perf_counter()
    theme = theme_rgb(theme)
    meshes, skipped = scope.usable_meshes(objects, what="retextured")
    lib = library.get_library(options)
    groups, members = _slot_groups(meshes)
    choices = core_retexture.plan(groups, np.array(theme), lib, randomize=options.randomize, seed=options.seed,
                                  space=options.color_space)
    writing.check_swatches([c.match.swatch for c in choices if c.match is not None])
    timings = {"plan": time.perf_counter() - start}
    flat = sorted({c.group.category for c in choices if c.match is None})
    with writing.writing(meshes):
        for choice in choices:
            if choice.match is None:
                material = materials.flat_material(choice.group.category, choice.color)
            else:
                material = materials.swatch_material(choice.match.swatch, tint=choice.tint)
            for obj, index in members[choice.group.key]:
                materials.assign_slot(obj, index, material)
                obj.fcol.slots[index].swatch_id = material.get(materials.SWATCH_ID, "")
    timings["write"] = time.perf_counter() - start - timings["plan"]
    notices = list(skipped) + writing.mapping_notices(meshes)
    if flat:
        notices.append(Notice(result.FLAT_COLOR, "no swatches of " + ", ".join(flat) + " in the library, used "
                                                 "flat colours"))
    message = f"Retextured {len(meshes)} object(s), {len(choices)} material group(s)"
    return Result("retexture", message, [o.name for o in meshes], notices, timings, {},
                  {"groups": len(choices)})


def guess_materials(objects) -> Result:
    """Guess again the material category of every slot of the objects."""
    meshes, skipped = scope.usable_meshes(objects, what="guessed")
    for obj in meshes:
        obj.fcol.slots.clear()
        slots.sync_slots(obj)
    return Result("guess_materials", f"Guessed the materials of {len(meshes)} object(s)", [o.name for o in meshes],
                  list(skipped))


def restore(objects) -> Result:
    """Put back exactly the materials the objects had before the extension first changed them."""
    meshes, skipped = scope.usable_meshes(objects, what="restored")
    changed = [o for o in meshes if o.fcol.has_originals]
    if not changed:
        return Result("restore", "The selected objects have their original materials already", [],
                      list(skipped), data={"nothing_to_do": True})
    with writing.writing(changed, own_meshes=False):
        restored = [o.name for o in changed if materials.restore_originals(o)]
    return Result("restore", f"Restored the original materials of {len(restored)} object(s)", restored,
                  list(skipped))
