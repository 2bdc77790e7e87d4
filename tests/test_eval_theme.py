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
    from furniture_colorizer.core import theme_presets

    presets = {tuple(np.round(np.asarray(theme_presets.preset_theme(t["id"])["rgb"]), 3).ravel())
               for t in theme_presets.preset_themes()}
    for _, _, rgb in test + tuning:
        assert tuple(np.round(rgb, 3).ravel()) not in presets


def test_seed_spread_gives_each_seeds_figures_and_counts_the_checks_it_meets():
    """The other K-means starts' figures are the means over renders of their own palettes' distances, and a
    check met with seed 0 but not with the others counts once."""
    n = len(eval_theme.SPREAD_SEEDS)
    # adapted beats Retexture by Theme with seed 0 (100 against 110) and loses with every other seed.
    own0 = {"no_theme": 300.0, "paper": 250.0, "retexture_by_theme": 110.0, "adapted": 100.0}
    rows, summary = {}, {}
    for m, own in own0.items():
        other = 200.0
        seeds = [(own + (30.0 if m == "adapted" else 0.0), other)] * n
        rows[m] = [{"own": own, "other": other, "seeds": seeds}, {"own": own, "other": other, "seeds": seeds}]
        summary[m] = {"own": own, "other": other, "specificity": own / other, "plausibility": -90.0 if m == "adapted"
                      else -100.0, "natural_ok": 1.0}
    spread = eval_theme.seed_spread(rows, summary, {"a": 0.1})
    assert spread["seeds"] == [0, *eval_theme.SPREAD_SEEDS]
    assert spread["methods"]["adapted"]["own"] == [100.0] + [130.0] * n
    assert spread["methods"]["adapted"]["specificity"] == [0.5] + [0.65] * n
    assert spread["checks_met_at_seeds"]["own <= retexture_by_theme"] == 1
    assert spread["checks_met_at_seeds"]["specificity <= 0.5"] == 1
    assert spread["checks_met_at_seeds"]["natural_ok = 1"] == n + 1


def _report(palette, state, own):
    return {"inputs": {"render": "r", "decisions": "d"},
            "methods": {"adapted": {"own": own, "specificity": 0.5}}, "strengths": None,
            "seed_spread": {"methods": {"adapted": {"own": [own, own]}}},
            "renders": [{"path": f".cache/x/run/bedroom/{state}.png", "palette": palette}]}


def test_fresh_runs_are_compared_by_decisions_figures_and_render_palettes():
    a = _report(["#010203"], "k1", 100.0)
    assert eval_theme.compare_runs(a, _report(["#010203"], "k1", 100.0)) == {
        "inputs_equal": True, "decisions_equal": True, "figures_equal": True,
        "largest_figure_difference": 0.0, "renders_equal": "1 of 1"}
    # The same written state (its key) in another folder, measured into another palette.
    moved = eval_theme.compare_runs(a, _report(["#010204"], "k1", 100.27))
    assert moved["decisions_equal"] and not moved["figures_equal"] and moved["renders_equal"] == "0 of 1"
    assert moved["largest_figure_difference"] == 0.27
    assert not eval_theme.compare_runs(a, _report(["#010203"], "k2", 100.0))["decisions_equal"]
