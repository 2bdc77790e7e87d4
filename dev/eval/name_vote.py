"""The designer's part names as evidence: a component whose own group or object name names a role takes it.

Measured by make eval-seg (the variant `with_names`), not shipped. The words are the model library's
(dev/build/model_library.py, ROLE_KEYWORDS: English, Spanish, Catalan, French, Italian, German, Portuguese,
Dutch), so the measure is circular wherever the labels were made from the same names:
  - Sweet Home 3D: the library keeps no group names per triangle, so the vote never fires there, and
    cross-validation on the training models cannot say whether it helps;
  - Kenney and Quaternius: part of their labels come from these names too (label source `names`).
`agreement` says how much: the share of the area the vote fires on whose label already is the named role.

A name that covers most of the model (MODEL_LEVEL_GROUP of the area) or repeats the model's own name
('bathroomCabinetDrawer') names the piece, not a part, and votes for nothing, as in the labelling.
"""

from __future__ import annotations

import numpy as np

from dev.build import model_library as lib
from furniture_colorizer.core import roles


def model_name_words(model_id: str) -> list:
    """The words of the file's own name, the last part of a library id ('kenney-bathroomCabinetDrawer')."""
    return lib.name_words(model_id.rsplit("-", 1)[-1])


def named_roles(model) -> np.ndarray:
    """(C,) the role index each component's own group name says in its category's vocabulary, -1 where none."""
    n = model.features.n_components
    evidence = model.evidence
    if evidence is None:
        return np.full(n, -1)
    vocabulary = roles.category(model.category).roles
    area = model.features.component_area
    group_area = {}
    for group, a in zip(evidence.group, area):
        group_area[group] = group_area.get(group, 0.0) + float(a)
    total = float(area.sum()) or 1.0
    own_name = model_name_words(model.id)
    out = np.full(n, -1)
    for i, group in enumerate(evidence.group):
        if not group or group_area[group] / total >= lib.MODEL_LEVEL_GROUP or lib.name_words(group) == own_name:
            continue
        found = lib.roles_in_names(model.category, group)
        if found:
            out[i] = vocabulary.index(found[0])
    return out


def vote(scores: np.ndarray, named: np.ndarray) -> np.ndarray:
    """Scores with every named component's score all on its named role (the name wins over the shape)."""
    named = np.asarray(named)
    fired = np.flatnonzero(named >= 0)
    if not len(fired):
        return scores
    scores = scores.copy()
    scores[fired] = 0.0
    scores[fired, named[fired]] = 1.0
    return scores


def agreement(named: np.ndarray, component_role: np.ndarray, area: np.ndarray) -> tuple:
    """(area the vote fires on, of it the area whose label is the named role)."""
    fired = np.asarray(named) >= 0
    return float(area[fired].sum()), float(area[fired & (named == component_role)].sum())
