"""The analysis report in chromium: axe-core finds nothing on it, whatever the impact, for a
study as the paper's (15 participants) and for a small one (the report's warnings shown)."""

from __future__ import annotations

import pytest

from analysis.report import write_report
from analysis.study import analyse
from analysis.synthetic import SyntheticStudy, write_synthetic_study
from analysis.tables import load_csv
from tests.frontend.test_protocol_form import all_axe_violations

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("spec", [SyntheticStudy(tlx_shift={"ms": 20.0}, samples_per_trial=30, seed=1),
                                  SyntheticStudy(participants=3, samples_per_trial=30, seed=2)],
                         ids=["15-participants", "3-participants"])
def test_axe_finds_nothing_on_the_report(spec, browser, axe, tmp_path, artifacts):
    tables = load_csv(write_synthetic_study(tmp_path / "data", spec))
    report = write_report(analyse(tables), tables, tmp_path / "out")["report"]
    # the report's own Content-Security-Policy allows no script: axe is added from outside
    ctx = browser.new_context(bypass_csp=True)
    try:
        page = ctx.new_page()
        page.goto(report.as_uri())
        assert page.locator("main h1").count() == 1
        if spec.participants < 5:
            assert "Groups too small for a test" in page.inner_text("main")
        page.screenshot(path=str(artifacts / f"70-report-{spec.participants}.png"))
        violations = all_axe_violations(page, axe)
    finally:
        ctx.close()
    assert not violations, violations
