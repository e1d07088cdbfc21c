"""The Data page's export of withdrawn participants: without the box ticked, a participant
who withdrew has their participants.csv row (with the reason) only; with it, their rows are
in the other files too, marked withdrawn = 1. Axe finds nothing on the page."""

from __future__ import annotations

import csv
import io
import re
import zipfile

import pytest

from tests.frontend.conftest import admin_context, enrol
from tests.frontend.test_protocol_form import all_axe_violations

pytestmark = pytest.mark.slow


def download(page, tmp_path, name: str) -> dict[str, list[dict]]:
    """Click the first study's export link; the CSV files of the zip as rows."""
    with page.expect_download() as info:
        page.get_by_role("link", name=re.compile("download the CSV export")).first.click()
    path = tmp_path / name
    info.value.save_as(path)
    with zipfile.ZipFile(path) as z:
        return {n.removesuffix(".csv"): list(csv.DictReader(io.TextIOWrapper(z.open(n), encoding="utf-8")))
                for n in z.namelist()}


def test_the_export_keeps_and_marks_withdrawn_participants_when_asked(server, browser, axe, tmp_path):
    enrolled = enrol(server, code="WD-1")
    admin = server.admin()
    try:
        # the experimenter withdraws them from the dashboard without a reason
        r = admin.post(f"/api/admin/participants/{enrolled['id']}/withdraw", json={})
        assert r.status_code == 200, r.text
    finally:
        admin.close()
    ctx = admin_context(browser, server)
    page = ctx.new_page()
    page.goto(server.url + "/admin/data")
    box = page.get_by_label("Include the data of participants who withdrew")
    box.wait_for()
    assert not box.is_checked()
    violations = all_axe_violations(page, axe)

    plain = download(page, tmp_path, "plain.zip")
    [row] = [r for r in plain["participants"] if r["participant_id"] == "WD-1"]
    assert row["status"] == "withdrawn"
    assert row["withdrawal_reason"] == "withdrawn by the experimenter"  # not the user name
    assert "WD-1" not in {r["participant_id"] for r in plain["events"]}

    box.check()
    full = download(page, tmp_path, "full.zip")
    events = [r for r in full["events"] if r["participant_id"] == "WD-1"]
    assert "withdrawn" in {r["kind"] for r in events}
    assert {r["withdrawn"] for r in events} == {"1"}
    assert {r["withdrawn"] for r in full["events"] if r["participant_id"] != "WD-1"} <= {"0"}
    assert '"admin"' not in "".join(r["payload"] for r in events)  # who did it is left out
    ctx.close()
    assert not violations, violations
