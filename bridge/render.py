"""Quick still renders of the current scene, for previews and tests."""

from __future__ import annotations

import math
from pathlib import Path

import bpy

ENGINES = ("CYCLES", "BLENDER_EEVEE")


def _engine_id(engine: str) -> str:
    # Blender 4.2-4.4 call the new EEVEE "BLENDER_EEVEE_NEXT"; 5.0 calls it "BLENDER_EEVEE" again.
    if engine in ("EEVEE", "BLENDER_EEVEE", "BLENDER_EEVEE_NEXT"):
        return "BLENDER_EEVEE" if bpy.app.version >= (4, 5, 0) else "BLENDER_EEVEE_NEXT"
    return engine


def render_still(path, *, engine: str = "CYCLES", resolution=(480, 320), samples: int = 16,
                 quiet: bool = False) -> Path:
    """Render the scene camera to a PNG at ``path`` and return its absolute path.

    Tuned for speed over quality: few samples and bounces on the CPU, with
    denoising to hide the noise that leaves. `quiet`: the render result is
    saved afterwards, so Blender prints no "Saved: <path>" line (a temporary
    path means nothing to whoever reads the log).
    """
    scene = bpy.context.scene
    if scene.camera is None:
        raise ValueError("the scene has no camera to render from")
    if engine not in ENGINES + ("EEVEE", "BLENDER_EEVEE_NEXT"):
        raise ValueError(f"unknown engine {engine!r}, expected one of {', '.join(ENGINES)}")
    engine = _engine_id(engine)

    path = Path(path).resolve()
    path.parent.mkdir(parents=True, exist_ok=True)

    render = scene.render
    render.engine = engine
    render.resolution_x, render.resolution_y = resolution
    render.resolution_percentage = 100
    render.image_settings.file_format = "PNG"
    render.image_settings.color_mode = "RGB"
    if not quiet:  # a quiet render saves its result itself: the scene keeps its own output path
        render.filepath = str(path)
        render.use_file_extension = False  # write exactly the path asked for

    if engine == "CYCLES":
        _setup_cycles(scene, samples)
    else:
        scene.eevee.taa_render_samples = samples

    if quiet:
        bpy.ops.render.render(write_still=False)
        bpy.data.images["Render Result"].save_render(str(path))
    else:
        bpy.ops.render.render(write_still=True)
    return path


def _setup_cycles(scene: bpy.types.Scene, samples: int) -> None:
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = samples
    cycles.use_adaptive_sampling = True
    cycles.adaptive_threshold = 0.05
    cycles.use_denoising = _has_oidn()
    if cycles.use_denoising:
        cycles.denoiser = "OPENIMAGEDENOISE"
    # Indoor light needs a couple of diffuse bounces; more costs time for little change.
    cycles.max_bounces = 4
    cycles.diffuse_bounces = 2
    cycles.glossy_bounces = 2
    cycles.transmission_bounces = 4
    cycles.transparent_max_bounces = 8
    cycles.caustics_reflective = False
    cycles.caustics_refractive = False


def _has_oidn() -> bool:
    """Whether this Blender was built with OpenImageDenoise (CPU denoising)."""
    try:
        import _cycles
    except ImportError:
        return False
    return bool(getattr(_cycles, "with_openimagedenoise", False))


def frame_objects(objects) -> None:
    """A three-quarter front view framing the objects, a sun and a grey sky."""
    from mathutils import Vector

    scene = bpy.context.scene
    bpy.context.view_layer.update()  # bound boxes follow the meshes' last edits
    corners = [o.matrix_world @ Vector(c) for o in objects for c in o.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, radius = (lo + hi) / 2, (hi - lo).length / 2
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.data.lens = 50
    distance = radius / math.tan(camera.data.angle / 2) * 1.1
    direction = Vector((-0.55, -1.0, 0.45)).normalized()
    camera.location = centre + direction * distance
    camera.rotation_euler = (centre - camera.location).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(camera)
    scene.camera = camera
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", type="SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(50), 0.0, math.radians(-30))
    scene.collection.objects.link(sun)
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    background = world.node_tree.nodes.get("Background")
    if background is not None:
        background.inputs["Color"].default_value = (0.6, 0.6, 0.62, 1.0)
        background.inputs["Strength"].default_value = 0.8
