"""The one conditional GET of config/http_cache.py: an ETag and a Cache-Control on every answer, a bodyless 304
when the browser names the tag in If-None-Match (compared weakly), the body otherwise; and the evidence videos
and plans that go through it."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.core.files.base import ContentFile
from django.http import HttpResponse
from django.test import RequestFactory
from django.urls import reverse

from calibration import plan_serving
from config.http_cache import IMMUTABLE, REVALIDATE, cached_response, conditional_response, etag_matches
from conflicts.models import ConflictEvidence
from tests.clip_factory import stored_clip
from tests.results_factory import CID, build_results

TAG = '"abc-12"'
BODY = b"the body"


def _get(if_none_match: str | None = None, **headers: str):
    if if_none_match is not None:
        headers["If-None-Match"] = if_none_match
    return RequestFactory().get("/file", headers=headers)


class Made:
    """``respond`` for the helper, counting its calls (a 304 must not read or render the body)."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self) -> HttpResponse:
        self.calls += 1
        return HttpResponse(BODY, content_type="image/webp")


def _answer(request, etag: str = TAG) -> tuple[HttpResponse, int]:
    made = Made()
    response = conditional_response(request, etag=etag, cache_control=REVALIDATE, respond=made)
    return response, made.calls


def test_without_if_none_match_the_body_comes_with_its_etag_and_cache_control() -> None:
    response, calls = _answer(_get())
    assert (response.status_code, response.content, calls) == (200, BODY, 1)
    assert response["ETag"] == TAG and response["Cache-Control"] == "private, no-cache"
    assert response["Content-Type"] == "image/webp"


@pytest.mark.parametrize("header", [TAG, f"W/{TAG}", f'"other", {TAG}', f'"other",W/{TAG} , "third"', "*"])
def test_a_named_tag_a_weak_one_one_in_a_list_or_a_star_is_a_bodyless_304_without_the_body_made(header) -> None:
    response, calls = _answer(_get(header))
    assert (response.status_code, response.content, calls) == (304, b"", 0)
    assert response["ETag"] == TAG and response["Cache-Control"] == REVALIDATE
    assert "Content-Type" not in response  # not text/html over the stored image's type


@pytest.mark.parametrize("header", ['"abc-13"', '"other", "abc"', "abc-12", "", " , "])
def test_another_tag_an_unquoted_one_or_an_empty_header_gets_the_body(header) -> None:
    response, calls = _answer(_get(header))
    assert (response.status_code, response.content, calls) == (200, BODY, 1)
    assert response["ETag"] == TAG


def test_a_weak_tag_of_the_server_matches_its_strong_form_and_itself() -> None:
    assert etag_matches(_get(TAG), f"W/{TAG}") and etag_matches(_get(f"W/{TAG}"), f"W/{TAG}")
    assert not etag_matches(_get('"abc-1"'), f"W/{TAG}")


def test_cached_response_is_the_helper_with_a_body_in_memory_and_headers_on_both_answers() -> None:
    kept = cached_response(_get(), BODY, etag=TAG, content_type="text/javascript", immutable=True, Vary="Accept")
    assert kept.status_code == 200 and kept.content == BODY and kept["Content-Type"] == "text/javascript"
    assert kept["Cache-Control"] == IMMUTABLE == "private, max-age=31536000, immutable" and kept["Vary"] == "Accept"
    again = cached_response(_get(TAG), BODY, etag=TAG, content_type="text/javascript", immutable=False, Vary="Accept")
    assert again.status_code == 304 and again.content == b"" and again["Vary"] == "Accept"
    assert again["Cache-Control"] == REVALIDATE and again["ETag"] == TAG


# --- The callers: evidence videos and plans --------------------------------------------------------------


@pytest.fixture
def evidence(study, owner, demo_clip: Path) -> ConflictEvidence:
    """An evidence row whose video is 4000 stored bytes (what the view serves; no rendering needed here)."""
    clip, _job = stored_clip(study, demo_clip, user=owner)
    row = ConflictEvidence(
        study=study, conflict_key=CID[1], camera="cam1", clip=clip, t_from=4.0, t_to=10.0, fps=10.0, frames=60
    )
    row.frames_with_video = row.frames_with_detections = 60
    row.fingerprint = "f" * 64
    row.video.save("cam1.webm", ContentFile(bytes(range(250)) * 16), save=False)
    row.save()
    return row


@pytest.mark.django_db
def test_an_evidence_video_is_revalidated_by_what_it_was_rendered_from(client_of, evidence) -> None:
    url = f"/evidence/{evidence.pk}/video.webm"
    first = client_of.get(url)
    assert first.status_code == 200 and first["ETag"] == f'"{"f" * 16}-4000"'
    assert first["Cache-Control"] == REVALIDATE and len(b"".join(first.streaming_content)) == 4000
    for header in (first["ETag"], f"W/{first['ETag']}"):
        again = client_of.get(url, headers={"If-None-Match": header, "Range": "bytes=0-99"})
        assert again.status_code == 304 and again.content == b"" and "Content-Type" not in again
        assert again["ETag"] == first["ETag"] and again["Cache-Control"] == REVALIDATE
    evidence.fingerprint = "e" * 64  # rendered again from other inputs: the held copy is stale
    evidence.save(update_fields=["fingerprint"])
    part = client_of.get(url, headers={"If-None-Match": first["ETag"], "Range": "bytes=0-99"})
    assert part.status_code == 206 and part["ETag"] == f'"{"e" * 16}-4000"'
    assert b"".join(part.streaming_content) == bytes(range(100))


@pytest.mark.django_db
def test_a_plans_304_neither_makes_the_display_copy_nor_says_text_html(client_of, study) -> None:
    build_results(study)
    original = reverse("site-plan", args=[study.site.pk])
    tag = client_of.get(original)["ETag"]
    unchanged = client_of.get(original, headers={"If-None-Match": tag})
    assert unchanged.status_code == 304 and "Content-Type" not in unchanged and unchanged["ETag"] == tag
    url = f"{original}?v={plan_serving.plan_version(study.site)}"
    tag = client_of.get(url)["ETag"]
    plan_serving._COPIES.clear()  # as after a restart: the copy is made again for a 200, not for a 304
    unchanged = client_of.get(url, headers={"If-None-Match": tag})
    assert unchanged.status_code == 304 and unchanged["Cache-Control"] == REVALIDATE
    assert "Content-Type" not in unchanged and not plan_serving._COPIES
    assert client_of.get(url).status_code == 200 and len(plan_serving._COPIES) == 1
