"""In Chromium: the printed report (issue 17) carries its page numbers, the study and the review's progress on
every page, as the browser's own Print dialog makes it.

The report prints through ``window.print()`` (its "Print / save as PDF" button); Playwright's ``page.pdf()`` is
that same print path without the dialog, so the PDF it returns is what a user saves (with the dialog's own
"Headers and footers" off). Its text is read back with pypdf. The running header and footer are CSS ``@page``
margin boxes (static/css/print.css and the report's ``<style>``), which Chromium draws since version 131.
"""

from __future__ import annotations

import io
import re
import unicodedata

import pytest
from pypdf import PdfReader

from conflicts.models import Conflict
from tests.browser.actions import _open, _until, log_in
from tests.results_factory import CID, build_results

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

EXTRA = 60  # with the scene's three, 63 conflicts: a table of several pages
PROGRESS = "3 of 63 conflicts reviewed (2 confirmed, 1 rejected, 60 not reviewed)"
A4_PT = (595, 842)  # 210 mm × 297 mm in PDF points, rounded
#: What the button's click reaches: ``window.print`` counts its calls instead of opening the dialog.
COUNT_PRINTS = "window.__prints = 0; window.print = () => { window.__prints += 1; };"


@pytest.fixture
def reviewed(study, north_team):
    """The scene with 60 more conflicts; two confirmed and one rejected, the rest not reviewed."""
    build_results(study, extra_conflicts=EXTRA)
    Conflict.objects.filter(study=study, conflict_id__in=[CID[1], CID[2]]).update(
        review_status=Conflict.Review.CONFIRMED
    )
    Conflict.objects.filter(study=study, conflict_id=CID[3]).update(review_status=Conflict.Review.REJECTED)
    return study


def _printed(page, study, scope: str) -> list[str]:
    """Open ``study``'s report of ``scope``, press its print button, and print it as the dialog does; returns
    each page's text (ligatures such as "ﬂ" spelled out)."""
    page.add_init_script(COUNT_PRINTS)
    _open(page, f"/studies/{study.pk}/report/?scope={scope}")
    _until(page, "[...document.querySelectorAll('[data-figure]')].every(el => el.dataset.ready === '1')")
    page.click("#print-report")
    assert page.evaluate("window.__prints") == 1, "the button opens the browser's print dialog"
    reader = PdfReader(io.BytesIO(page.pdf(prefer_css_page_size=True)))
    for sheet in reader.pages:
        assert (round(float(sheet.mediabox.width)), round(float(sheet.mediabox.height))) == A4_PT
    return [unicodedata.normalize("NFKC", sheet.extract_text()) for sheet in reader.pages]


def _running_header_and_footer(pages: list[str], header: str, progress: str) -> None:
    """Each page says which page of how many it is, the site and study, and how far the review has got."""
    for number, text in enumerate(pages, start=1):
        assert re.findall(r"Page (\d+) of (\d+)", text) == [(str(number), str(len(pages)))], text
        assert header in text, text
        assert progress in text, text


def test_every_printed_page_has_its_number_the_study_and_the_review_progress_and_whole_conflict_ids(
    strict_page, owner, site, reviewed
) -> None:
    log_in(strict_page, owner.username)
    pages = _printed(strict_page, reviewed, "all")
    assert len(pages) >= 3, "the report, its plots and a table of 63 conflicts take several pages"
    # "Main & 1st": the space after the "&" (written as a CSS escape) is kept, and so are those after commas.
    _running_header_and_footer(pages, f"{site.name} · {reviewed.name}", PROGRESS)
    assert all("Traffic conflict study · every flagged conflict, including rejected ones" in t for t in pages)
    assert f"Review: {PROGRESS}." in pages[0]
    assert "It includes conflicts no one has reviewed yet" in pages[0]
    ids = list(Conflict.objects.filter(study=reviewed).values_list("conflict_id", flat=True))
    assert len(ids) == 3 + EXTRA
    words = {word for text in pages for word in text.split()}
    assert [cid for cid in ids if cid not in words] == []  # "3-4-54050" on one line, never "3-4-" and "54050"


def test_a_report_with_no_conflict_in_its_selection_prints_its_header_and_page_numbers_too(
    strict_page, owner, site, study, north_team
) -> None:
    build_results(study)  # three conflicts, none reviewed: the default selection (confirmed only) is empty
    log_in(strict_page, owner.username)
    pages = _printed(strict_page, study, "confirmed")
    assert "No conflicts in this selection." in pages[-1]
    _running_header_and_footer(
        pages, f"{site.name} · {study.name}", "0 of 3 conflicts reviewed (0 confirmed, 0 rejected, 3 not reviewed)"
    )
    assert all("Traffic conflict study · confirmed conflicts only" in t for t in pages)
