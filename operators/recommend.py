"""Recommend Scheme (paper section 5.2): the MRF over the scene's objects, its samples, preset themes.

fcol.recommend_scheme works on the selected mesh objects, or on every mesh
object of the scene when none is selected; objects with "Lock" on
(Object.fcol.scheme_lock) always take part, fixed, so that recommending
again re-optimises the others around them (the paper's refinement). It
samples, stores the best distinct samples on the scene (Scene.fcol.
scheme_samples, ranked by energy) and applies the best one. Objects whose
category has no image objects in the database (wall, floor) keep their
materials. As everywhere, everything is checked and planned before the
scene is changed.
"""

import threading

import bpy
from bpy.props import FloatProperty, IntProperty, StringProperty

from ..app import Options
from ..core.errors import ColorizerError
from . import report


class FCOL_OT_recommend_scheme(bpy.types.Operator):
    """Recommend a colour scheme for the selected furniture (all of the scene if nothing is selected) from the \
theme: MCMC over the database's image objects, then colorize every object by its chosen one. Esc stops it and \
keeps the best sample so far"""

    bl_idname = "fcol.recommend_scheme"
    bl_label = "Recommend Scheme"
    bl_options = {"REGISTER", "UNDO"}

    max_sweeps: IntProperty(name="Max sweeps", default=Options.scheme_max_sweeps, min=1,
                            description="Stop sampling after this many sweeps if the energy is not stable yet",
                            options={"SKIP_SAVE"})
    max_seconds: FloatProperty(name="Max seconds", default=-1.0,
                               description="Stop sampling after this many seconds (-1: the panel's setting)",
                               options={"SKIP_SAVE"})

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.mode == "OBJECT"

    def _start(self, context):
        settings = context.scene.fcol
        overrides = {"scheme_max_sweeps": self.max_sweeps}
        if self.max_seconds > 0:
            overrides["scheme_max_seconds"] = self.max_seconds
        return report.app("recommend").start(context.selected_objects, settings.theme(),
                                   report.options(context, **overrides), scene=context.scene)

    def execute(self, context):
        # Scripts and the headless commands: sample here, then write.
        try:
            job = self._start(context)
        except ColorizerError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        job.sample()
        return report.run(self, lambda: report.app("recommend").finish(job))[0]

    def invoke(self, context, event):
        if context.window is None:
            return self.execute(context)
        try:
            self._job = self._start(context)
        except ColorizerError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        # The sampler is numpy only; Blender data is read before and written after, in this thread.
        self._thread = threading.Thread(target=self._job.sample, daemon=True)
        self._thread.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0.0, 1.0)
        context.workspace.status_text_set("Recommending a scheme... Esc: stop and keep the best so far")
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.stop()
        if event.type != "TIMER":
            return {"RUNNING_MODAL"} if event.type == "ESC" else {"PASS_THROUGH"}
        context.window_manager.progress_update(self._job.fraction)
        if self._thread.is_alive():
            return {"RUNNING_MODAL"}
        self._end(context)
        return report.run(self, lambda: report.app("recommend").finish(self._job))[0]

    def cancel(self, context):
        self._job.stop()
        self._thread.join()
        self._end(context)

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)


class FCOL_OT_apply_scheme_sample(bpy.types.Operator):
    """Colorize the scene by one of the stored samples of the last recommendation"""

    bl_idname = "fcol.apply_scheme_sample"
    bl_label = "Apply Sample"
    bl_options = {"REGISTER", "UNDO"}

    index: IntProperty(name="Sample", min=0, description="Which stored sample, 0 the best")

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.mode == "OBJECT"

    def execute(self, context):
        return report.run(self, lambda: report.app("recommend").apply_sample(context.scene, self.index,
                                                                            report.options(context)))[0]


class FCOL_OT_theme_from_preset(bpy.types.Operator):
    """Set the five theme colours to a preset theme"""

    bl_idname = "fcol.theme_from_preset"
    bl_label = "Theme from Preset"
    bl_options = {"REGISTER", "UNDO"}

    preset: StringProperty(name="Preset", description="Id of the preset theme (empty: the one picked in the panel)",
                           options={"SKIP_SAVE"})

    def execute(self, context):
        settings = context.scene.fcol
        ident = self.preset or ("" if settings.theme_preset in ("", "NONE") else settings.theme_preset)
        try:
            if not ident:
                raise ColorizerError("No preset theme chosen: pick one in the Recommend Scheme panel")
            from ..core import theme_presets

            theme = theme_presets.preset_theme(ident)
        except ColorizerError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        settings.set_theme(theme["rgb"])
        self.report({"INFO"}, f"Theme set to {theme['name']}: {' '.join(theme['colors'])}")
        return {"FINISHED"}


classes = (FCOL_OT_recommend_scheme, FCOL_OT_apply_scheme_sample, FCOL_OT_theme_from_preset)
