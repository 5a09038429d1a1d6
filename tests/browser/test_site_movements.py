"""In Chromium: the site's movements are learned from its studies, drawn on the plan, renamed and deleted."""

from __future__ import annotations

import pytest

from conflicts.models import SiteMovement
from tests.browser.actions import log_in
from tests.results_factory import analysed_study, eastbound_cars

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_the_engineer_learns_draws_renames_and_deletes_the_site_s_movements(page, owner, site) -> None:
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    analysed_study(site, owner, "Tue", eastbound_cars(1, 2, seed=1))
    log_in(page, owner.username)
    page.goto(f"/sites/{site.pk}/")
    with page.expect_navigation():
        page.click("#site-movements-link")
    assert "No movements yet" in page.locator("#movement-table").inner_text()
    with page.expect_navigation():
        page.click("#learn-movements")  # one study of two cars: too few for a movement
    assert "at least three vehicle tracks" in page.locator(".messages").inner_text()
    analysed_study(site, owner, "Wed", eastbound_cars(1, 2, seed=2))
    page.reload()
    assert "from 2 analysed studies" in page.locator("#learn-movements").inner_text()
    with page.expect_navigation():
        page.click("#learn-movements")
    assert "Learned 1 movement" in page.locator(".messages").inner_text()
    page.wait_for_selector("#movements-plot[data-ready='1']")
    assert page.evaluate("document.querySelector('#movements-plot').data.map(t => t.name)") == ["EB through"]
    row = page.locator("#movement-table tbody tr")
    assert row.count() == 1
    row.locator("input[name=name]").fill("Main St EB")
    with page.expect_navigation():
        row.locator("button[value=save]").click()
    assert "Main St EB" in page.locator(".messages").inner_text()
    assert SiteMovement.objects.get(site=site).name == "Main St EB"
    page.wait_for_selector("#movements-plot[data-ready='1']")
    assert page.evaluate("document.querySelector('#movements-plot').data.map(t => t.name)") == ["Main St EB"]
    with page.expect_navigation():
        page.locator("#movement-table tbody tr button[value=delete]").click()
    assert "deleted" in page.locator(".messages").inner_text()
    assert not SiteMovement.objects.filter(site=site).exists()
    assert errors == []
