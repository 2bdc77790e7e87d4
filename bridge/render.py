"""Quick still renders of the current scene, for previews and tests."""

from __future__ import annotations

from pathlib import Path

import bpy

ENGINES = ("CYCLES", "BLENDER_EEVEE")


def _engine_id(engine: str) -> str:
    # Blender 4.2-4.4 call the new EEVEE "BLENDER_EEVEE_NEXT"; 5.0 calls it "BLENDER_EEVEE" again.
    if engine in ("EEVEE", "BLENDER_EEVEE", "BLENDER_EEVEE_NEXT"):
        return "BLENDER_EEVEE" if bpy.app.version >= (4, 5, 0) else "BLENDER_EEVEE_NEXT"
    return engine


def render_still(path, *, engine: str = "CYCLES", resolution=(480, 320), samples: int = 16) -> Path:
    """Render the scene camera to a PNG at ``path`` and return its absolute path.

    Tuned for speed over quality: few samples and bounces on the CPU, with
    denoising to hide the noise that leaves.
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
    render.filepath = str(path)
    render.use_file_extension = False  # write exactly the path asked for

    if engine == "CYCLES":
        _setup_cycles(scene, samples)
    else:
        scene.eevee.taa_render_samples = samples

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
