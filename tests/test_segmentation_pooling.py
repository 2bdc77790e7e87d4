"""Which categories share their family's classifier (dev/train/segmentation.py POOLED), and the out-of-fold
measurement that chose them, on the real model library."""

import pytest

from dev.train import segmentation as training
from furniture_colorizer.core import roles

pytestmark = pytest.mark.library


@pytest.fixture(scope="module")
def train_models():
    return [m for m in training.load_models(log=lambda *_: None) if m.split == "train"]


def test_a_pooled_category_shares_the_classifier_of_its_whole_family(train_models):
    groups, assignment = training.plan(train_models)
    cases = [c for c in roles.FURNITURE if roles.category(c).roles == roles.category("wardrobe").roles]
    assert assignment["wardrobe"][0] == assignment["bookcase"][0] == assignment["nightstand"][0]
    assert set(groups[assignment["wardrobe"][0]]) == set(cases)
    assert assignment["coffee_table"][0] == assignment["side_table"][0]
    # Those whose own models scored about as well or better out of fold keep their own classifier.
    for c in ("dining_table", "desk", "cabinet", "chair", "armchair"):
        assert assignment[c][0] == c and groups[c] == [c]
    assert "cross-validation" in assignment["wardrobe"][1]


def test_without_pooling_each_category_with_enough_models_has_its_own(train_models):
    groups, assignment = training.plan(train_models, pooled=())
    for c in training.POOLED:
        assert assignment[c][0] == c and groups[c] == [c]


def test_the_measurement_compares_own_and_family_out_of_fold(train_models):
    cases = [m for m in train_models if m.category in ("wardrobe", "nightstand", "tv_stand", "cabinet")]
    gains = training.pooling_gains(cases, rounds=8, lam=1.0, log=lambda *_: None)
    once = training.pooling_gains(cases, rounds=8, lam=1.0, log=lambda *_: None, fold_seeds=(0,))
    # nightstand and tv_stand have fewer than MIN_MODELS: they always share, nothing to measure.
    assert set(gains) == {"cabinet", "wardrobe"}
    own, pooled, kin = gains["wardrobe"]
    assert set(kin) == {"cabinet", "nightstand", "tv_stand"}
    assert 0.0 <= own <= 1.0 and 0.0 <= pooled <= 1.0
    # Three assignments of the models to the folds are averaged, not the first one alone.
    assert gains["cabinet"][:2] != once["cabinet"][:2]
