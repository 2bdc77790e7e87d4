"""dev.eval.seg_errors: the per-model role errors of the shipped classifiers, on the committed test library."""

from pathlib import Path

import numpy as np
import pytest

from dev import paths
from dev.eval import seg_errors
from dev.train import segmentation as training
from furniture_colorizer.core import segmentation as seg


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    classifiers = seg.ClassifierSet.load(paths.DATABASE / "segmentation")
    models = training.load_models(paths.TEST_LIBRARY, tmp_path_factory.mktemp("features"),
                                  log=lambda *_: None, texture_root=None)
    return models, seg_errors.model_errors(classifiers, models)


def test_each_model_is_listed_worst_first_with_its_wrong_area(rows):
    models, found = rows
    assert len(found) == len(models) >= 3
    accuracies = [r["role_accuracy"] for r in found]
    assert accuracies == sorted(accuracies)
    for r in found:
        assert 0.0 <= r["role_accuracy"] <= 1.0
        # The wrong components hold the rest of the area, largest first.
        shares = [w[3] for w in r["wrong"]]
        assert shares == sorted(shares, reverse=True)
        assert r["role_accuracy"] + sum(shares) == pytest.approx(1.0, abs=1e-3)
        assert all(truth != predicted for _, truth, predicted, _ in r["wrong"])


def test_the_wrong_components_are_those_the_classifier_mislabels(rows):
    models, found = rows
    classifiers = seg.ClassifierSet.load(paths.DATABASE / "segmentation")
    by_id = {m.id: m for m in models}
    for r in found:
        m = by_id[r["id"]]
        predicted = seg_errors.predicted_roles(classifiers.for_category(m.category), m)
        assert [w[0] for w in sorted(r["wrong"])] == list(np.flatnonzero(predicted != m.component_role))


def test_the_listing_names_each_component_by_group_and_material():
    names = seg_errors.component_names(Path(paths.TEST_LIBRARY))
    assert names and all(" / " in n for listing in names.values() for n in listing)
