"""What an action did, as data: the objects it changed, its notices, its timings."""

from __future__ import annotations

from dataclasses import dataclass, field

# Notice kinds. A notice is a warning when the user asked for something that
# was not (fully) done; "info" notices only describe.
FALLBACK = "segmentation_fallback"      # no usable classifier: every component took its category's first role
FLAT_COLOR = "flat_color"               # the library has no swatch of a material category
SKIPPED = "skipped"                     # an object the action could not work on, and why
NO_COUNTERPART = "no_counterpart"       # scene by example: no reference of the object's category
NOT_A_NODE = "not_a_node"               # recommend: an object without image objects of its category (walls)
SAMPLER_CAP = "sampler_cap"             # recommend stopped at a cap before the energy was stable
ALL_LOCKED = "all_locked"               # recommend: every object locked
LOW_CONFIDENCE = "low_confidence"       # a photo match the matcher is unsure of
TOUCHES_EDGE = "touches_edge"           # a photo's object mask runs along the photo's edge: the fit says little
SEVERAL_PIECES = "several_pieces"       # a photo's object mask is in separate pieces and no box was given
CANCELLED = "cancelled"                 # the user stopped a long action; the best so far was kept
BOX_MAPPED = "box_mapped"               # swatches box-projected in object space: the mesh got no FCOL_UV map

KEPT_BY_USER = "kept_by_user"           # guess categories: a category set by hand was kept
NO_CATEGORY = "no_category"             # guess categories: nothing plausible found

WARNINGS = {KEPT_BY_USER, NO_CATEGORY, FALLBACK, FLAT_COLOR, SKIPPED, NO_COUNTERPART, SAMPLER_CAP, ALL_LOCKED,
            LOW_CONFIDENCE, CANCELLED, TOUCHES_EDGE, SEVERAL_PIECES, BOX_MAPPED}


@dataclass(frozen=True)
class Notice:
    kind: str
    text: str
    objects: tuple = ()

    @property
    def is_warning(self) -> bool:
        return self.kind in WARNINGS


@dataclass
class Result:
    action: str
    message: str
    changed: list = field(default_factory=list)      # names of the objects whose materials were written
    notices: list = field(default_factory=list)      # Notice
    timings: dict = field(default_factory=dict)      # seconds per stage
    reports: dict = field(default_factory=dict)      # object name -> JSON-able report of what it wears now
    data: dict = field(default_factory=dict)         # action-specific, JSON-able (samples, record, photo ...)

    @property
    def warnings(self) -> list:
        return [n for n in self.notices if n.is_warning]

    def summary(self) -> str:
        """The message and the warnings, in one line (the operator's report)."""
        return "; ".join([self.message] + [("skipped " if n.kind == SKIPPED else "") + n.text
                                            for n in self.warnings])

    def as_json(self) -> dict:
        return {"action": self.action, "message": self.message, "changed": list(self.changed),
                "notices": [{"kind": n.kind, "text": n.text, "objects": list(n.objects)} for n in self.notices],
                "timings": dict(self.timings), "reports": self.reports, "data": self.data}
