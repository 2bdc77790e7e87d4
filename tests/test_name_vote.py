"""dev.eval.name_vote: the designer's part names as a vote, on the built Kenney library (make models)."""

import numpy as np
import pytest

from dev.eval import name_vote
from dev.train import segmentation as training
from furniture_colorizer.core import roles

pytestmark = pytest.mark.library


@pytest.fixture(scope="module")
def kenney():
    return {m.id: m for m in training.load_outside("kenney_furniture_kit", log=lambda *_: None)}


def test_a_part_named_drawer_or_door_votes_for_it_and_the_model_name_votes_for_nothing(kenney):
    model = kenney["kenney-kitchenCabinetDrawer"]
    vocabulary = roles.category(model.category).roles
    named = name_vote.named_roles(model)
    for i, group in enumerate(model.evidence.group):
        if group.startswith("drawer"):
            assert vocabulary[named[i]] == "drawer", (i, group)
        elif group.startswith("door"):
            assert vocabulary[named[i]] == "door", (i, group)
        else:  # 'kitchenCabinetDrawer', the root object named after the model: the piece, not a drawer
            assert named[i] == -1, (i, group)


def test_the_vote_puts_each_named_component_on_its_role_and_leaves_the_rest(kenney):
    model = kenney["kenney-kitchenCabinetDrawer"]
    named = name_vote.named_roles(model)
    n, k = model.features.n_components, len(roles.category(model.category).roles)
    scores = np.random.default_rng(0).random((n, k))
    voted = name_vote.vote(scores, named)
    fired = named >= 0
    assert fired.any() and not fired.all()
    assert (voted[fired].argmax(axis=1) == named[fired]).all()
    assert np.array_equal(voted[~fired], scores[~fired])


def test_agreement_measures_how_often_the_label_already_is_the_named_role(kenney):
    model = kenney["kenney-kitchenCabinetDrawer"]
    named = name_vote.named_roles(model)
    area = model.features.component_area
    fired, agreeing = name_vote.agreement(named, model.component_role, area)
    assert fired == pytest.approx(area[named >= 0].sum())
    # The handles sit in the door and drawer objects: named door or drawer, labelled handle.
    assert 0 < agreeing < fired
