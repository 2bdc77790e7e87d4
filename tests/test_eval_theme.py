"""The theme evaluation's theme sets (dev/eval/theme.py): the test themes and the tuning themes never meet."""

import numpy as np

from dev.eval import theme as eval_theme


def test_the_tuning_themes_are_no_test_theme_and_have_the_same_kinds():
    test = eval_theme.pick_themes()
    tuning = eval_theme.tuning_themes()
    assert len(test) == len(tuning) == eval_theme.COOL + eval_theme.PASTEL + eval_theme.DARK + eval_theme.OTHER
    assert not {label for label, _, _ in test} & {label for label, _, _ in tuning}
    # No theme twice, within a set or across them: the file holds some themes under two entries.
    colours = [tuple(np.round(rgb, 4).ravel()) for _, _, rgb in test + tuning]
    assert len(set(colours)) == len(colours)
    assert sorted(kind for _, kind, _ in test) == sorted(kind for _, kind, _ in tuning)
    for _, kind, rgb in tuning:
        assert eval_theme.theme_kind(rgb) == kind and rgb.shape == (5, 3)
        assert len({tuple(np.round(c, 3)) for c in rgb}) == 5
    # None of either set is a shipped preset.
    from furniture_colorizer.bridge import recommend as scheme

    presets = {tuple(np.round(np.asarray(scheme.preset_theme(t["id"])["rgb"]), 3).ravel())
               for t in scheme.preset_themes()}
    for _, _, rgb in test + tuning:
        assert tuple(np.round(rgb, 3).ravel()) not in presets
