"""Malformed input to the upload and study endpoints gets a 400 with a reason and changes nothing
(issue 16, items 4, 10, 11): bodies that are not JSON objects, wrong types, NaN/Infinity, huge numbers,
deep nesting, over-long and control-character names."""

from __future__ import annotations

import datetime as dt
import hashlib
import json

import pytest
from django.core.exceptions import ValidationError
from django.test import Client

from video_ingest.models import Clip, Study, Upload
from video_ingest.services import study_create
from video_ingest.uploads import content_fingerprint, part_path

pytestmark = pytest.mark.django_db

DATA = bytes(range(256)) * 2000


def _good_start(study) -> dict[str, object]:
    return {
        "camera_id": study.site.cameras.get(name="cam1").pk,
        "filename": "cam1.avi",
        "size": len(DATA),
        "fingerprint": content_fingerprint(DATA),
        "start_offset_s": 2.5,
    }


def _with(study, **changes: object) -> bytes:
    body = _good_start(study)
    for key, value in changes.items():
        if value is _MISSING:
            body.pop(key)
        else:
            body[key] = value
    return json.dumps(body).encode()


_MISSING = object()

RAW_BODIES = {
    "not json": b"camera_id=1&size=5",
    "empty": b"",
    "a list": b"[1, 2, 3]",
    "a number": b"5",
    "null": b"null",
    "a string": b'"hello"',
    "deep nesting": b"[" * 100_000 + b"]" * 100_000,
    "ragged nesting": b'{"camera_id": [[1], [2, [3]]], "size": 5}',
    "NaN literal": b'{"camera_id": 1, "filename": "a.avi", "size": 5, "start_offset_s": NaN}',
    "not UTF-8": b'{"filename": "\xff\xfe"}',
    "a 20,000-digit integer": b'{"camera_id": 1, "filename": "a.avi", "size": ' + b"9" * 20_000 + b"}",
    "100 KB of padding": b'{"pad": "' + b"x" * 100_000 + b'"}',
}


def _field_cases(study) -> dict[str, bytes]:
    return {
        "camera_id as a string": _with(study, camera_id="1"),
        "camera_id as a boolean": _with(study, camera_id=True),
        "camera_id as a fraction": _with(study, camera_id=1.5),
        "camera_id beyond a BigInteger": _with(study, camera_id=10**30),
        "camera_id missing": _with(study, camera_id=_MISSING),
        "size as a list": _with(study, size=[5]),
        "size negative": _with(study, size=-5),
        "size beyond a BigInteger": _with(study, size=10**30),
        "size null": _with(study, size=None),
        "filename as a number": _with(study, filename=5),
        "filename as an object": _with(study, filename={"a": 1}),
        "filename of 100,000 characters": _with(study, filename="a" * 100_000 + ".avi"),
        "fingerprint as a number": _with(study, fingerprint=5),
        "fingerprint not hex": _with(study, fingerprint="z" * 64),
        "fingerprint too long": _with(study, fingerprint="a" * 65),
        'offset "nan"': _with(study, start_offset_s="nan"),
        'offset "inf"': _with(study, start_offset_s="inf"),
        'offset "-Infinity"': _with(study, start_offset_s="-Infinity"),
        "offset 1e400 (infinite)": _with(study, start_offset_s=1e400).replace(b"Infinity", b"1e400"),
        "offset 1e300": _with(study, start_offset_s=1e300),
        "offset null": _with(study, start_offset_s=None),
        "offset as a list": _with(study, start_offset_s=[1.0]),
        "offset as a boolean": _with(study, start_offset_s=True),
    }


def test_the_good_body_is_accepted(client_of, study) -> None:
    response = client_of.post(f"/api/studies/{study.pk}/uploads/", _with(study), content_type="application/json")
    assert response.status_code == 201, response.content
    assert Upload.objects.get().start_offset_s == 2.5


def test_every_malformed_start_body_is_a_400_with_a_reason_and_creates_nothing(client_of, study) -> None:
    cases = {**RAW_BODIES, **_field_cases(study)}
    for name, body in cases.items():
        response = client_of.post(f"/api/studies/{study.pk}/uploads/", body, content_type="application/json")
        assert response.status_code == 400, f"{name}: {response.status_code} {response.content[:200]!r}"
        assert isinstance(response.json().get("error"), str), name
    assert not Upload.objects.exists()


def _started(client_of, study) -> dict:
    response = client_of.post(f"/api/studies/{study.pk}/uploads/", _with(study), content_type="application/json")
    return response.json()


def _put(client: Client, upload_id: str, query: str, body: bytes, **headers: str):
    return client.generic(
        "PUT", f"/api/uploads/{upload_id}/chunk{query}", body, content_type="application/octet-stream", **headers
    )


def test_malformed_chunks_are_refused_and_change_nothing(client_of, study) -> None:
    state = _started(client_of, study)
    chunk = DATA[: state["chunk_bytes"]]
    digest = hashlib.sha256(chunk).hexdigest()
    assert _put(client_of, state["id"], "?offset=0", chunk, HTTP_X_CHUNK_SHA256=digest).status_code == 200
    at = len(chunk)
    upload = Upload.objects.get()
    before = (upload.received_bytes, part_path(upload).read_bytes())
    nxt = DATA[at : at + 1000]
    nxt_digest = hashlib.sha256(nxt).hexdigest()
    cases = {
        "no offset": ("", nxt, nxt_digest, 400),
        "negative offset": ("?offset=-1", nxt, nxt_digest, 400),
        "offset 1e3": ("?offset=1e3", nxt, nxt_digest, 400),
        "offset not a number": ("?offset=abc", nxt, nxt_digest, 400),
        "offset of 30 digits": ("?offset=" + "9" * 30, nxt, nxt_digest, 400),
        "no digest": (f"?offset={at}", nxt, "", 400),
        "digest not hex": (f"?offset={at}", nxt, "z" * 64, 400),
        "wrong digest": (f"?offset={at}", nxt, digest, 400),
        "the chunk again at 0": ("?offset=0", chunk, digest, 409),
        "beyond the end": (f"?offset={at + 10**12}", nxt, nxt_digest, 409),
    }
    for name, (query, body, sha, status) in cases.items():
        response = _put(client_of, state["id"], query, body, HTTP_X_CHUNK_SHA256=sha)
        assert response.status_code == status, f"{name}: {response.status_code} {response.content[:200]!r}"
        assert isinstance(response.json().get("error"), str), name
        assert response.json()["received_bytes"] == at, name
        upload.refresh_from_db()
        assert (upload.received_bytes, part_path(upload).read_bytes()) == before, name


def test_completing_with_any_body_before_the_end_is_refused_and_makes_no_clip(client_of, study) -> None:
    state = _started(client_of, study)
    for body in [b"", b"[]", b"null", b'{"force": true}', b"[" * 50_000]:
        response = client_of.post(f"/api/uploads/{state['id']}/complete", body, content_type="application/json")
        assert response.status_code == 400
        assert "bytes have arrived" in response.json()["error"]
    assert not Clip.objects.exists()
    assert Upload.objects.get().status == Upload.Status.RECEIVING


def test_an_upload_name_loses_folders_control_characters_and_excess_length(client_of, study) -> None:
    long_name = "../../etc/" + "x" * 500 + "\r\n\x00<b>\u202e.avi"
    response = client_of.post(
        f"/api/studies/{study.pk}/uploads/", _with(study, filename=long_name), content_type="application/json"
    )
    assert response.status_code == 201, response.content
    name = Upload.objects.get().filename
    assert len(name) <= 200
    assert name.endswith(".avi")
    assert "/" not in name and not any(ord(c) < 32 or c == "\u202e" for c in name)
    assert response.json()["filename"] == name


def test_a_study_name_of_100000_characters_is_refused(client_of, site) -> None:
    response = client_of.post(
        f"/sites/{site.pk}/studies/", {"name": "n" * 100_000, "recorded_on": "2026-03-14", "start_time": "10:00"}
    )
    assert response.status_code == 400
    assert not Study.objects.exists()
    with pytest.raises(ValidationError, match="keep it to 200"):
        study_create(site=site, name="n" * 100_000, recorded_on=dt.date(2026, 3, 14), start_time=dt.time(10))
    assert not Study.objects.exists()


def test_a_study_name_is_one_line_and_its_notes_have_a_limit(client_of, site) -> None:
    response = client_of.post(
        f"/sites/{site.pk}/studies/",
        {"name": "Peak\r\nSet-Cookie: x", "recorded_on": "2026-03-14", "start_time": "10:00", "notes": "a\r\nb"},
    )
    assert response.status_code == 302
    study = Study.objects.get()
    assert study.name == "Peak Set-Cookie: x"
    assert study.notes == "a\nb"
    too_long = {"name": "Long notes", "recorded_on": "2026-03-14", "start_time": "10:00", "notes": "x" * 20_000}
    assert client_of.post(f"/sites/{site.pk}/studies/", too_long).status_code == 400
    assert Study.objects.count() == 1


def _refuse(name: str) -> None:
    raise ValueError(f"invalid JSON constant {name}")


def test_no_way_in_stores_a_non_finite_offset_and_the_clips_api_stays_valid_json(
    client_of, study, owner, demo_clip
) -> None:
    from tests.clip_factory import stored_clip
    from video_ingest.uploads import clip_create_from_file, upload_start

    camera = study.site.cameras.get(name="cam1")
    for bad in [float("nan"), float("inf"), -float("inf"), 1e300]:
        with pytest.raises(ValidationError, match="start offset"):
            clip_create_from_file(
                study=study,
                camera=camera,
                source=demo_clip,
                original_name="cam1.avi",
                start_offset_s=bad,
                user=owner,
                move=False,
                enqueue=False,
            )
        with pytest.raises(ValidationError, match="start offset"):
            upload_start(study=study, camera=camera, filename="a.avi", size_bytes=10, user=owner, start_offset_s=bad)
    assert not Clip.objects.exists() and not Upload.objects.exists()
    # A row stored before these checks still gives valid JSON (null), never "Infinity".
    clip, _job = stored_clip(study, demo_clip, user=owner)
    Clip.objects.filter(pk=clip.pk).update(start_offset_s=float("inf"), fps=float("nan"))
    body = client_of.get(f"/api/studies/{study.pk}/clips/").content
    clips = json.loads(body, parse_constant=_refuse)["clips"]
    assert (clips[0]["start_offset_s"], clips[0]["fps"]) == (None, None)
    # The clip's clock drift (s/h; docs/clock-offsets.md) is in the API beside its offset.
    Clip.objects.filter(pk=clip.pk).update(clock_drift_s_per_h=1.5)
    clips = json.loads(client_of.get(f"/api/studies/{study.pk}/clips/").content, parse_constant=_refuse)["clips"]
    assert clips[0]["clock_drift_s_per_h"] == 1.5
