"""In Chromium: every page works under the Content-Security-Policy, and hostile names stay text in the plots.

The policy allows only the app's own script files (no inline script, no eval), so a page that relied on an
inline handler or on code generated at run time (plotly's WebGL traces) would break silently: the browser
reports each blocked thing as a ``securitypolicyviolation`` event, which these tests collect.
"""

from __future__ import annotations

import pytest

from conflicts.models import Conflict
from tests.browser.actions import _open, _until, log_in
from tests.clip_factory import stored_clip
from tests.results_factory import CID, build_results

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

LINK = '<a href="javascript:alert(1)">click</a>'
SHORT_LINK = '<a href="//e.vil">x</a>'  # a conflict type has at most 32 characters


@pytest.fixture
def hostile(study, north_team):
    build_results(study)
    for conflict in Conflict.objects.filter(study=study):
        conflict.conflict_type = SHORT_LINK  # what an unchecked "change type" stored before
        conflict.zone = LINK
        conflict.save(update_fields=["conflict_type", "zone"])
    zone = study.site.zones.get()
    zone.name = LINK
    zone.save(update_fields=["name"])
    return study


def _plots_ready(page) -> int:
    """Wait until every plot of the page has drawn; returns how many there are."""
    plots = "[...document.querySelectorAll('[data-figure], [data-src]')]"
    _until(page, f"{plots}.every(el => el.dataset.ready === '1')")
    return int(page.evaluate(f"{plots}.length"))


def test_the_pages_run_under_the_policy_with_no_violation_and_no_error(strict_page, owner, hostile) -> None:
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    log_in(page, owner.username)
    first = Conflict.objects.get(study=hostile, conflict_id=CID[1]).pk
    urls = [
        f"/studies/{hostile.pk}/",
        f"/studies/{hostile.pk}/results/",
        f"/studies/{hostile.pk}/conflicts/",
        f"/conflicts/{first}/",
        f"/studies/{hostile.pk}/tracks/1/",
        f"/studies/{hostile.pk}/summary/",
        f"/sites/{hostile.site.pk}/movements/",
        f"/cameras/{hostile.site.cameras.get(name='cam1').pk}/calibrate/",
        "/jobs/",
    ]
    drawn = 0
    for url in urls:
        _open(page, url)
        drawn += _plots_ready(page)
        assert page.evaluate("window.__violations") == [], url
        assert "script-src 'self';" in _policy(page, url), url
    assert drawn >= 6  # the overview, heat map, TTC curve, speeds, replay, path, profiles, box plot …
    assert errors == []


def _policy(page, url: str) -> str:
    response = page.request.get(url)
    return response.headers.get("content-security-policy", "")


def test_hostile_names_are_drawn_as_text_never_as_links_and_no_chart_goes_to_the_cloud(
    strict_page, owner, hostile
) -> None:
    page = strict_page
    log_in(page, owner.username)
    _open(page, f"/studies/{hostile.pk}/summary/")
    _plots_ready(page)
    _open(page, f"/studies/{hostile.pk}/results/")
    _plots_ready(page)
    assert page.locator(".js-plotly-plot svg a").count() == 0
    assert page.locator(".js-plotly-plot [data-title='Share chart...'], .modebar-btn[data-attr*='Cloud']").count() == 0
    # The zone's name is in the heat map as the characters typed, not as markup.
    names = page.evaluate("document.querySelector('#heatmap-plot').data.map(t => t.name)")
    assert any("&#60;a href" in str(n) for n in names)
    page.hover("#heatmap-plot")
    assert page.evaluate("window.__violations") == []


def test_deleting_a_clip_still_asks_first_without_an_inline_handler(strict_page, owner, study, demo_clip) -> None:
    page = strict_page
    from video_ingest.models import Clip

    clip, _ = stored_clip(study, demo_clip, user=owner)
    log_in(page, owner.username)
    _open(page, f"/studies/{study.pk}/")
    asked: list[str] = []
    page.once("dialog", lambda dialog: (asked.append(dialog.message), dialog.dismiss()))
    page.locator("form[data-confirm] button[type=submit]").first.click()
    page.wait_for_timeout(300)
    assert asked and "Delete this clip" in asked[0]
    assert Clip.objects.filter(pk=clip.pk).exists()  # dismissed: nothing sent
    page.once("dialog", lambda dialog: dialog.accept())
    with page.expect_navigation():
        page.locator("form[data-confirm] button[type=submit]").first.click()
    assert not Clip.objects.filter(pk=clip.pk).exists()
    assert page.evaluate("window.__violations") == []
