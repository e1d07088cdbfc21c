"""A study from one's own protocol on the dashboard: upload it, see its problems with their
lines, correct the text, see the plan, make the study; the protocol menu shows its whole
text; axe finds nothing on the page."""

from __future__ import annotations

from importlib import resources

import pytest

from tests.frontend.conftest import admin_context

pytestmark = pytest.mark.slow

SHORT = resources.files("study_protocol").joinpath("protocols", "short.yaml").read_text()
STUDY = "uploaded protocol study"


def all_axe_violations(page, axe_source: str) -> list[dict]:
    """Every axe-core violation of the page, whatever its impact."""
    if not page.evaluate("typeof window.axe !== 'undefined'"):
        page.add_script_tag(content=axe_source)
    return page.evaluate("""async () => {
        const r = await axe.run(document, {resultTypes: ["violations"]});
        return r.violations.map(v => ({id: v.id, impact: v.impact, help: v.help,
                                       nodes: v.nodes.map(n => n.target.join(" ")).slice(0, 5)}));
    }""")


def test_an_uploaded_protocol_is_checked_previewed_and_made_a_study(server, browser, axe, artifacts):
    ctx = admin_context(browser, server)
    page = ctx.new_page()
    page.goto(server.url + "/admin/studies")
    page.wait_for_selector("#studies h2 a")
    # the bundled protocols' descriptions are shown whole, not cut off by a menu
    for value in ("default", "short"):
        label = page.locator(f"label:has(input[value={value}])")
        assert label.is_visible()
        assert page.evaluate("(el) => el.scrollWidth <= el.clientWidth + 1", label.element_handle())
    assert "2 test trials of 3 min per condition" in page.inner_text("#study-form")
    violations = all_axe_violations(page, axe)

    page.fill("#study-name", STUDY)
    page.get_by_label("my own protocol file: upload it or paste its text").check()
    bad = SHORT.replace("kind: training", "kind: practice")
    bad_line = next(i for i, line in enumerate(bad.splitlines(), start=1) if "practice" in line)
    page.set_input_files("#protocol-file", files=[{"name": "mine.yaml", "mimeType": "text/yaml",
                                                   "buffer": bad.encode()}])
    problem = page.locator("#protocol-result li").first
    problem.wait_for()
    assert f"Line {bad_line}, trials[0].kind" in problem.inner_text()
    assert "training" in problem.inner_text()  # it says what is allowed
    page.screenshot(path=str(artifacts / "40-protocol-problems.png"), full_page=True)
    violations += all_axe_violations(page, axe)
    # making the study of a bad protocol is refused: it is checked first
    page.get_by_role("button", name="Make the study").click()
    page.wait_for_timeout(500)
    assert "/admin/studies" == page.url.removeprefix(server.url)
    assert "problem" in page.inner_text("#protocol-result")

    page.fill("#protocol-text", SHORT.replace("label: Method B", "label: The blue method"))
    assert page.inner_text("#protocol-result") == ""  # an old result is not shown for a new text
    page.get_by_role("button", name="Check the protocol").click()
    page.wait_for_selector("#protocol-result h3:has-text('The protocol is ready')")
    preview = page.inner_text("#protocol-result")
    for text in ("The blue method", "maps/noah", "action_map", "ms first", "latin square",
                 "1. training, 4 s; 2. test, 6 s", "nasa_tlx, likert", "18 steps"):
        assert text in preview, text
    page.screenshot(path=str(artifacts / "41-protocol-preview.png"), full_page=True)
    violations += all_axe_violations(page, axe)

    page.get_by_role("button", name="Make the study").click()
    page.wait_for_url("**/admin/studies/*")
    page.wait_for_selector(f"#study-title:has-text('{STUDY}')")
    ctx.close()
    assert not violations, violations
