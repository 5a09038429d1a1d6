"""In Chromium: a conflict page seen again costs the network little (issue 17: ~8 MB a visit over a VPN).

The site has a plan like the demo's (a 1600-pixel painted PNG of megabytes) and the conflict has its video
evidence; the second visit must come in under 1.5 MB: the plan, plotly.js and the static files from the
browser's cache (versioned URLs, or a 304 on their ETag), the videos revalidated (a 304), not downloaded again.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from django.core.files.base import ContentFile

from conflicts.models import Conflict
from tests.browser.actions import log_in
from tests.browser.transfer import Transfers
from tests.evidence_factory import evidence_inputs, run_evidence
from tests.results_factory import CID

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

REPEAT_LIMIT = 1_500_000


def heavy_plan_png() -> bytes:
    """A 1600×1600 plan with texture (as the demo's painted one), several megabytes as PNG; the test scene's
    road at y = 8–12 m is kept (20 m square at 1.25 cm a pixel)."""
    rng = np.random.default_rng(7)
    image = (rng.random((1600, 1600, 3)) * 60 + 140).astype(np.uint8)
    return cv2.imencode(".png", cv2.GaussianBlur(image, (3, 3), 0))[1].tobytes()


def test_a_conflict_page_seen_again_transfers_under_one_and_a_half_megabytes(
    page, owner, study, demo_clip: Path
) -> None:
    evidence_inputs(study, demo_clip, user=owner)
    assert run_evidence(study, CID[1]).state == "succeeded"
    site = study.site
    plan = heavy_plan_png()
    assert len(plan) > 3_000_000
    site.plan_image.save("plan.png", ContentFile(plan), save=False)
    site.plan_pixel_to_plan = [[0.0125, 0.0, 0.0], [0.0, -0.0125, 20.0], [0.0, 0.0, 1.0]]  # 20 m square
    site.save()
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    log_in(page, owner.username)
    transfers = Transfers(page)
    url = f"/conflicts/{conflict.pk}/"

    def go() -> None:
        page.goto(url)
        page.wait_for_selector("#replay-plot[data-ready='1']")
        page.wait_for_function("[...document.querySelectorAll('video.evidence-video')].every(v => v.readyState >= 2)")

    first = transfers.visit(go)
    assert page.locator("video.evidence-video").count() == 2
    plan_loaded = page.evaluate("document.querySelector('#replay-plot')._fullLayout.images.length")
    assert plan_loaded == 1, "the plan is drawn under the replay"
    again = transfers.visit(go)
    assert again < REPEAT_LIMIT, f"{again:,} bytes on the repeat visit (first {first:,}): {transfers.largest()}"
    assert again < first / 3
