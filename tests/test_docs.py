"""The documentation holds together: the README is one page that links every page of
``docs/``, and every relative link of the README, CONTRIBUTING.md and ``docs/*.md`` (a file,
and a ``#heading`` in it) points at something that exists."""

import re

import pytest

from .conftest import ROOT

LINK = re.compile(r"\]\(([^)\s]+)\)")
PAGES = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]


def _anchors(text: str) -> set[str]:
    """GitHub's anchors of a page's headings: lower case, punctuation dropped, spaces as '-'."""
    heads = (line.lstrip("#").strip() for line in text.splitlines() if line.startswith("#"))
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in heads}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_points_at_a_file_and_heading_that_exist(page):
    broken = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):
            continue  # https:, mailto:
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in _anchors(file.read_text()):
            broken.append(f"{target}: no heading #{anchor} in {file.name}")
    assert not broken, f"{page.name}: " + "; ".join(broken)


def test_the_readme_links_every_page_of_docs():
    readme = ROOT / "README.md"
    linked = {(ROOT / t.partition("#")[0]).resolve() for t in LINK.findall(readme.read_text())}
    missing = [p.name for p in sorted((ROOT / "docs").glob("*.md")) if p.resolve() not in linked]
    assert not missing, f"README.md does not link docs/{', docs/'.join(missing)}"


def test_the_api_reference_is_what_the_docstrings_give():
    """``docs/api.md`` is generated (``python docs/make_api_reference.py``): a docstring or a
    signature changed without regenerating it fails here."""
    import runpy

    make = runpy.run_path(str(ROOT / "docs" / "make_api_reference.py"))
    assert (ROOT / "docs" / "api.md").read_text() == make["render"](), \
        "docs/api.md is out of date: run python docs/make_api_reference.py"


def test_the_api_reference_documents_what_a_result_holds():
    """``Result.scenario`` is a ``ResolvedScenario`` (not exported): the reference shows it, and
    a class's inherited members (``Scenario.digest``, from ``ScenarioKeys``) with its own."""
    text = (ROOT / "docs" / "api.md").read_text()
    assert "### `ppc_mujoco.simulation.prepare.ResolvedScenario`" in text and "* `n_steps` (property)" in text
    scenario = text.split("### `ppc_mujoco.Scenario`")[1].split("\n### ")[0]
    assert "* `digest` (property)" in scenario and "* `controller` (property)" in scenario
