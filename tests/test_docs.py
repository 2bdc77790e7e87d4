"""The README and docs/evaluation.md agree with the reports and show files that exist (no Blender needed)."""

import copy
import re

import pytest

from dev import report

ROOT = report.paths.ROOT
README_MAX_LINES = 350
# Markdown images, ![alt](path), and HTML ones, <img src="path">.
IMAGE = re.compile(r"!\[[^\]]*\]\(\s*([^)\s]+)[^)]*\)|<img[^>]*\ssrc=\"([^\"]+)\"")
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


@pytest.fixture(scope="module")
def reports():
    return report.load(report.paths.REPORTS)


def test_the_evaluation_page_is_what_the_reports_give(reports):
    committed = report.EVALUATION.read_text()
    assert committed == report.evaluation(reports), \
        "docs/evaluation.md differs from reports/*.json: run `make report` and commit it"


def test_the_readme_headline_figures_are_what_the_reports_give(reports):
    readme = report.README.read_text()
    assert readme == report.readme_with_headline(readme, reports), \
        "the README's headline figures differ from reports/*.json: run `make report` and commit it"


def test_a_figure_that_differs_from_its_report_is_caught(reports):
    changed = copy.deepcopy(reports)
    changed["segmentation"]["sources"]["sh3d"]["local+global+context"]["role_accuracy"] = 0.123
    changed["bench"]["cold"]["first_recommend_over_blender_start_s"] = 9.87
    page, readme = report.evaluation(changed), report.readme_with_headline(report.README.read_text(), changed)
    assert "| 0.123 |" in page and page != report.EVALUATION.read_text()
    assert "| 9.87 s |" in readme and readme != report.README.read_text()


def test_the_readme_without_its_generated_block_is_refused(reports):
    with pytest.raises(ValueError, match="headline figures"):
        report.readme_with_headline("# A README\n", reports)


def test_the_readme_is_short():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines, at most {README_MAX_LINES}"


def test_the_readme_names_the_two_first_commands():
    text = (ROOT / "README.md").read_text()
    assert "make demo" in text and "make test" in text


def images(path):
    return [a or b for a, b in IMAGE.findall(path.read_text())]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_image_a_doc_shows_exists(doc):
    shown = images(doc)
    if doc.name in ("README.md", "evaluation.md"):  # both show pictures: none found means the pattern broke
        assert shown, f"{doc.name} shows no image: the pattern no longer finds them"
    missing = [src for src in shown if not (doc.parent / src).is_file()]
    assert not missing, f"{doc.name} shows images that do not exist: {missing}"


def test_the_image_pattern_finds_both_forms(tmp_path):
    doc = tmp_path / "x.md"
    doc.write_text('![a](docs/images/a.png) and <img src="b.jpg" width="320">\n')
    assert images(doc) == ["docs/images/a.png", "b.jpg"]


def make_targets() -> set:
    text = (ROOT / "Makefile").read_text()
    return {m for m in re.findall(r"^([A-Za-z0-9_.-]+):(?!=)", text, re.M)}


def test_every_make_target_the_docs_name_exists():
    named = set()
    for doc in DOCS:
        text = doc.read_text()
        named |= set(re.findall(r"`make ([a-z0-9-]+)", text))
        for row in re.findall(r"^\| (`make [^|]*)\|", text, re.M):  # a table row: `make a`, `b`, `c`
            named |= {token.removeprefix("make ") for token in re.findall(r"`([^`]+)`", row)}
    assert {"demo", "test", "report", "docs-images"} <= named
    assert not named - make_targets(), f"the docs name make targets the Makefile lacks: {named - make_targets()}"


def test_every_development_module_the_docs_name_exists():
    named = set()
    for doc in DOCS:
        named |= set(re.findall(r"python -m (dev(?:\.[a-z_]+)+)", doc.read_text()))
    assert "dev.demo" in named
    missing = [m for m in sorted(named) if not (ROOT / (m.replace(".", "/") + ".py")).is_file()
               and not (ROOT / m.replace(".", "/") / "__init__.py").is_file()]
    assert not missing, f"the docs name modules that do not exist: {missing}"


def test_every_report_has_its_section(reports):
    page = report.EVALUATION.read_text()
    assert not [name for name in reports if f"`reports/{name}.json`" not in page]


def test_every_link_into_the_evaluation_page_finds_its_section():
    headings = {report.anchor(h) for h in re.findall(r"^#+ (.+)$", report.EVALUATION.read_text(), re.M)}
    fragments = re.findall(r"\(docs/evaluation\.md#([^)]+)\)", (ROOT / "README.md").read_text())
    assert fragments, "the README links to no section of docs/evaluation.md"
    assert not set(fragments) - headings, f"links to sections that do not exist: {set(fragments) - headings}"


def test_a_heading_anchor_is_the_renderers():
    assert report.anchor("Colorize from a photo") == "colorize-from-a-photo"
    assert report.anchor("What the theme measure allows") == "what-the-theme-measure-allows"
