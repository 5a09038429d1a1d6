"""The files every results page loads come once: the plan as a small display copy, plotly.js and the overview's data
with ETags (a 304 when the browser has them).

Issue 17: the 4.7 MB plan PNG had no Cache-Control or ETag and came again with every conflict page.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from django.core.files.base import ContentFile
from django.urls import reverse

from conflicts import selectors as sel
from tests.results_factory import build_results

pytestmark = pytest.mark.django_db


def _big_plan(site) -> bytes:
    rng = np.random.default_rng(3)
    png = cv2.imencode(".png", (rng.random((2400, 3200, 3)) * 255).astype(np.uint8))[1].tobytes()
    site.plan_image.save("plan.png", ContentFile(png), save=False)
    site.plan_pixel_to_plan = [[0.01, 0.0, 0.0], [0.0, -0.01, 24.0], [0.0, 0.0, 1.0]]
    site.save()
    return png


def test_the_plots_ask_for_a_versioned_display_copy_that_a_browser_revalidates(client_of, study) -> None:
    build_results(study)
    original = _big_plan(study.site)
    backdrop = sel.plan_backdrop(site=study.site)
    assert backdrop is not None
    assert backdrop.url.startswith(reverse("site-plan", args=[study.site.pk]) + "?v=")
    assert (backdrop.width_px, backdrop.height_px) == (3200, 2400), "placed by the original's pixels"
    response = client_of.get(backdrop.url)
    assert response.status_code == 200
    assert response["Content-Type"] == "image/webp"
    assert response["Cache-Control"] == "private, no-cache" and response["ETag"]
    copy = cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_UNCHANGED)
    assert max(copy.shape[:2]) == 1600 and copy.shape[1] / copy.shape[0] == pytest.approx(4 / 3, abs=0.01)
    assert len(response.content) < len(original) / 4
    again = client_of.get(backdrop.url, headers={"if-none-match": response["ETag"]})
    assert again.status_code == 304 and again.content == b""


def test_a_new_plan_gets_a_new_url(client_of, study) -> None:
    build_results(study)
    old = sel.plan_backdrop(site=study.site)
    _big_plan(study.site)
    new = sel.plan_backdrop(site=study.site)
    assert old is not None and new is not None and old.url != new.url


def test_the_original_plan_is_revalidated_by_its_etag(client_of, study) -> None:
    build_results(study)
    url = reverse("site-plan", args=[study.site.pk])
    response = client_of.get(url)
    assert response.status_code == 200 and response["Content-Type"] == "image/png"
    assert response["Cache-Control"] == "private, no-cache" and response["ETag"]
    body = b"".join(response.streaming_content)
    assert cv2.imdecode(np.frombuffer(body, np.uint8), cv2.IMREAD_UNCHANGED).shape[:2] == (300, 400)
    assert client_of.get(url, headers={"if-none-match": response["ETag"]}).status_code == 304


def test_plotly_js_is_kept_a_year_and_a_304_when_asked_again(client_of) -> None:
    url = reverse("vendor-plotly") + "?v=1"
    response = client_of.get(url, headers={"accept-encoding": "gzip"})
    assert response.status_code == 200 and response["Content-Encoding"] == "gzip"
    assert "immutable" in response["Cache-Control"] and response["ETag"]
    again = client_of.get(url, headers={"accept-encoding": "gzip", "if-none-match": response["ETag"]})
    assert again.status_code == 304 and again.content == b""


def test_the_overview_data_is_a_304_when_the_browser_has_it(client_of, study) -> None:
    build_results(study)
    url = f"/studies/{study.pk}/results/overview.json"
    response = client_of.get(url, headers={"accept-encoding": "gzip"})
    assert response.status_code == 200 and response["ETag"] and response["Cache-Control"] == "private, no-cache"
    again = client_of.get(url, headers={"accept-encoding": "gzip", "if-none-match": response["ETag"]})
    assert again.status_code == 304 and again.content == b""
