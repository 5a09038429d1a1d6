"""JSON endpoints for resumable chunked uploads and clip lists (used by static/js/upload.js).

POST   /api/studies/<id>/uploads/        {"camera_id", "filename", "size", "fingerprint", "start_offset_s"}
                                         -> upload state (an unfinished one for the same file, i.e. the
                                         same name, size and fingerprint, is resumed). ``fingerprint``:
                                         ``video_ingest.uploads.content_fingerprint`` of the file (hex);
                                         without one an upload is never resumed
GET    /api/uploads/<uuid>/              -> {"id", "received_bytes", "size_bytes", "chunk_bytes", ...}
PUT    /api/uploads/<uuid>/chunk?offset=N  raw bytes, header X-Chunk-SHA256 (hex, required) -> upload
                                         state; 409 with "received_bytes" when N is not the committed
                                         offset (also when another chunk is being written at N)
POST   /api/uploads/<uuid>/complete      -> {"clip_id", "job_id", "job_url"}; 400 when the assembled
                                         file's size or fingerprint is not the declared one (discarded)
DELETE /api/uploads/<uuid>/              abandon: the part file is removed
GET    /api/studies/<id>/clips/          -> {"clips": [...]}

Every refusal is a 4xx with ``{"error": "..."}``; a malformed body (not a JSON object, wrong types,
NaN/Infinity, out-of-range numbers) is refused before anything is written.
"""

from __future__ import annotations

import re
import uuid

from django.conf import settings
from django.core.exceptions import ValidationError
from django.http import HttpRequest, JsonResponse
from django.views.decorators.http import require_GET, require_http_methods, require_POST

from accounts.selectors import signed_in_user
from calibration.models import Camera
from jobs.models import Job
from jobs.progress import live_progress
from jobs.selectors import job_as_dict
from video_ingest.inputs import MAX_OFFSET_S, BadInput, finite_float, int_field, json_object, str_field
from video_ingest.models import Upload
from video_ingest.selectors import clip_as_dict, clips_of, study_get, upload_get
from video_ingest.uploads import (
    UploadConflict,
    upload_abort,
    upload_complete,
    upload_receive_chunk,
    upload_start,
)


def _error(message: str, status: int = 400, **extra: object) -> JsonResponse:
    return JsonResponse({"error": message, **extra}, status=status)


def _upload_state(upload: Upload) -> dict[str, object]:
    return {
        "id": str(upload.pk),
        "filename": upload.filename,
        "camera_id": upload.camera_id,
        "size_bytes": upload.size_bytes,
        "received_bytes": upload.received_bytes,
        "chunk_bytes": settings.UPLOAD_CHUNK_BYTES,
        "status": upload.status,
    }


_DIGITS = re.compile(r"[0-9]{1,19}")


@require_POST
def uploads_start(request: HttpRequest, study_id: int) -> JsonResponse:
    study = study_get(user=request.user, study_id=study_id)
    try:
        body = json_object(request.body)
        camera_id = int_field(body, "camera_id", minimum=1)
        size = int_field(body, "size")
        filename = str_field(body, "filename", max_chars=4096)
        fingerprint = str_field(body, "fingerprint", max_chars=64) if "fingerprint" in body else ""
        offset_s = finite_float(body.get("start_offset_s", 0.0), "start_offset_s", limit=MAX_OFFSET_S)
    except BadInput as exc:
        return _error(f"{exc} Send JSON with camera_id, filename, size, fingerprint and optionally start_offset_s.")
    camera = Camera.objects.filter(site=study.site, pk=camera_id).first()
    if camera is None:
        return _error("Choose one of this site's cameras for the clip.")
    try:
        upload = upload_start(
            study=study,
            camera=camera,
            filename=filename,
            size_bytes=size,
            user=signed_in_user(request),
            start_offset_s=offset_s,
            fingerprint=fingerprint,
        )
    except ValidationError as exc:
        return _error(" ".join(exc.messages))
    return JsonResponse(_upload_state(upload), status=201)


@require_http_methods(["GET", "DELETE"])
def upload_detail(request: HttpRequest, upload_id: uuid.UUID) -> JsonResponse:
    upload = upload_get(user=request.user, upload_id=upload_id)
    if request.method == "DELETE":
        upload_abort(upload=upload)
        return JsonResponse({"deleted": True})
    return JsonResponse(_upload_state(upload))


@require_http_methods(["PUT"])
def upload_chunk(request: HttpRequest, upload_id: uuid.UUID) -> JsonResponse:
    upload = upload_get(user=request.user, upload_id=upload_id)
    offset_text = request.GET.get("offset", "")
    length_text = request.META.get("CONTENT_LENGTH") or ""
    if not _DIGITS.fullmatch(offset_text) or not _DIGITS.fullmatch(length_text):
        return _error(
            "Give the chunk's byte offset as ?offset=N and send a Content-Length.",
            received_bytes=upload.received_bytes,
        )
    offset, length = int(offset_text), int(length_text)
    try:
        upload = upload_receive_chunk(
            upload=upload,
            offset=offset,
            stream=request,  # type: ignore[arg-type]  # HttpRequest reads like a binary file
            length=length,
            sha256=request.headers.get("X-Chunk-SHA256", ""),
        )
    except UploadConflict as conflict:
        return _error(str(conflict), status=409, received_bytes=conflict.expected_offset)
    except ValidationError as exc:
        upload = Upload.objects.filter(pk=upload.pk).first() or upload
        return _error(" ".join(exc.messages), received_bytes=upload.received_bytes)
    return JsonResponse(_upload_state(upload))


@require_POST
def upload_finish(request: HttpRequest, upload_id: uuid.UUID) -> JsonResponse:
    upload = upload_get(user=request.user, upload_id=upload_id)
    try:
        clip, job = upload_complete(upload=upload)
    except ValidationError as exc:
        return _error(" ".join(exc.messages))
    return JsonResponse({"clip_id": clip.pk, "job_id": job.pk, "job_url": f"/jobs/{job.pk}/"})


@require_GET
def study_clips(request: HttpRequest, study_id: int) -> JsonResponse:
    study = study_get(user=request.user, study_id=study_id)
    return JsonResponse({"clips": [clip_as_dict(clip) for clip in clips_of(study=study)]})


@require_GET
def study_jobs_api(request: HttpRequest, study_id: int) -> JsonResponse:
    study = study_get(user=request.user, study_id=study_id)
    jobs = live_progress(list(Job.objects.filter(study=study).select_related("site")[:100]))  # one query for all
    return JsonResponse({"jobs": [job_as_dict(job, live=False) for job in jobs]})
