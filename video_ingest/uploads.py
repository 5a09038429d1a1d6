"""Resumable chunked uploads: start, receive a chunk at an offset, complete into a clip.

Protocol (see ``video_ingest/api.py``): the browser starts an upload (or gets back the one it had
started for the same file, with how many bytes arrived), then sends chunks in order with their
offset and SHA-256. A chunk that arrives twice (the response was lost) overwrites itself; a
chunk with a wrong digest is refused and the part file is cut back, so a dropped connection
costs at most one chunk. ``complete`` turns the part file into a Clip and queues validation.
"""

from __future__ import annotations

import hashlib
import os
import re
from datetime import timedelta
from pathlib import Path
from typing import BinaryIO

from django.conf import settings
from django.contrib.auth.models import User
from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils import timezone

from calibration.models import Camera
from config.storage import delete_stored, store_file
from jobs.models import Job
from video_ingest.models import Clip, Study, Upload

_COPY_BLOCK = 1024 * 1024


class UploadConflict(Exception):
    """The chunk's offset is not where the upload stands; the client should resume from there."""

    def __init__(self, expected_offset: int) -> None:
        super().__init__(f"Expected a chunk at byte {expected_offset}.")
        self.expected_offset = expected_offset


def safe_filename(name: str) -> str:
    """The file's base name with anything but letters, digits, ``._-`` replaced (no paths)."""
    base = os.path.basename(name.replace("\\", "/")).strip()
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", base).strip("._") or "clip"
    return cleaned[:200]


def part_path(upload: Upload) -> Path:
    return Path(settings.UPLOAD_PARTIAL_DIR) / f"{upload.pk}.part"


def upload_start(
    *,
    study: Study,
    camera: Camera,
    filename: str,
    size_bytes: int,
    user: User,
    start_offset_s: float = 0.0,
) -> Upload:
    """Begin an upload, or resume the same user's unfinished upload of the same file."""
    if camera.site_id != study.site_id:
        raise ValidationError(f"Camera {camera.name!r} is not at this study's site.")
    if size_bytes <= 0:
        raise ValidationError(f"{filename} is empty (0 bytes); choose the clip file itself.")
    if size_bytes > settings.UPLOAD_MAX_BYTES:
        raise ValidationError(
            f"{filename} is {size_bytes / 1024**3:.1f} GB, above this server's limit of "
            f"{settings.UPLOAD_MAX_BYTES / 1024**3:.1f} GB; split it or ask your administrator."
        )
    existing = Upload.objects.filter(
        study=study,
        camera=camera,
        filename=filename,
        size_bytes=size_bytes,
        created_by=user,
        status=Upload.Status.RECEIVING,
    ).first()
    if existing is not None:
        on_disk = part_path(existing).stat().st_size if part_path(existing).exists() else 0
        if on_disk != existing.received_bytes:
            # The server stopped between writing and recording a chunk: trust neither more
            # than the other, resume from the smaller.
            existing.received_bytes = min(on_disk, existing.received_bytes)
            _truncate(part_path(existing), existing.received_bytes)
            existing.save(update_fields=["received_bytes", "updated_at"])
        return existing
    upload = Upload.objects.create(
        study=study,
        camera=camera,
        filename=filename,
        size_bytes=size_bytes,
        start_offset_s=start_offset_s,
        created_by=user,
    )
    path = part_path(upload)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.touch()
    return upload


def _truncate(path: Path, size: int) -> None:
    if path.exists():
        with open(path, "r+b") as handle:
            handle.truncate(size)


def upload_receive_chunk(*, upload: Upload, offset: int, stream: BinaryIO, length: int, sha256: str = "") -> Upload:
    """Write ``length`` bytes from ``stream`` at ``offset``; verify the chunk's digest if given."""
    if upload.status != Upload.Status.RECEIVING:
        raise ValidationError("This upload is already complete.")
    if offset > upload.received_bytes or offset < 0:
        raise UploadConflict(upload.received_bytes)
    if length <= 0 or offset + length > upload.size_bytes:
        raise ValidationError(
            f"A chunk of {length} bytes at {offset} does not fit a file of {upload.size_bytes} bytes."
        )
    path = part_path(upload)
    digest = hashlib.sha256()
    written = 0
    with open(path, "r+b" if path.exists() else "w+b") as handle:
        handle.seek(offset)
        handle.truncate(offset)  # a re-sent chunk replaces what followed it
        while written < length:
            block = stream.read(min(_COPY_BLOCK, length - written))
            if not block:
                break
            handle.write(block)
            digest.update(block)
            written += len(block)
    if written != length or (sha256 and digest.hexdigest() != sha256.lower()):
        _truncate(path, offset)
        Upload.objects.filter(pk=upload.pk).update(received_bytes=offset)
        upload.received_bytes = offset
        raise ValidationError(
            f"The chunk at byte {offset} arrived damaged ({written} of {length} bytes, or a "
            "different checksum); it was discarded, send it again."
        )
    upload.received_bytes = offset + length
    Upload.objects.filter(pk=upload.pk).update(received_bytes=upload.received_bytes)
    return upload


def upload_complete(*, upload: Upload) -> tuple[Clip, Job]:
    """Turn a fully received upload into a Clip and queue its validation job."""
    if upload.received_bytes != upload.size_bytes:
        raise ValidationError(
            f"Only {upload.received_bytes} of {upload.size_bytes} bytes have arrived; send the rest before completing."
        )
    path = part_path(upload)
    if not path.exists() or path.stat().st_size != upload.size_bytes:
        raise ValidationError("The uploaded data is missing on the server; upload the file again.")
    clip, job = clip_create_from_file(
        study=upload.study,
        camera=upload.camera,
        source=path,
        original_name=upload.filename,
        start_offset_s=upload.start_offset_s,
        user=upload.created_by,
        move=True,
    )
    Upload.objects.filter(pk=upload.pk).update(status=Upload.Status.COMPLETE, clip=clip)
    return clip, job


def upload_abort(*, upload: Upload) -> None:
    part_path(upload).unlink(missing_ok=True)
    upload.delete()


def clip_create_from_file(
    *,
    study: Study,
    camera: Camera,
    source: Path,
    original_name: str,
    start_offset_s: float,
    user: User | None,
    move: bool,
    enqueue: bool = True,
) -> tuple[Clip, Job]:
    """Store ``source`` as a new clip of ``camera`` and queue its validation, all or nothing.

    ``enqueue=False`` leaves the job queued but unsent, for callers that run it in-process.
    """
    from jobs.services import job_create, job_enqueue

    if camera.site_id != study.site_id:
        raise ValidationError(f"Camera {camera.name!r} is not at this study's site.")
    size = source.stat().st_size
    stored = store_file(source=source, name=f"studies/{study.pk}/clips/{safe_filename(original_name)}", move=move)
    try:
        with transaction.atomic():
            clip = Clip.objects.create(
                study=study,
                camera=camera,
                file=stored,
                original_name=original_name,
                size_bytes=size,
                start_offset_s=start_offset_s,
                uploaded_by=user,
            )
            job = job_create(
                kind=Job.Kind.VALIDATE_CLIP,
                site=study.site,
                study=study,
                clip=clip,
                subject=f"{camera.name}: {original_name}",
                created_by=user,
            )
            if enqueue:
                job_enqueue(job=job)
    except Exception:
        delete_stored(stored)  # no orphan file when the rows could not be written
        raise
    return clip, job


def uploads_prune_abandoned(*, older_than: timedelta) -> int:
    """Delete unfinished uploads untouched for ``older_than`` (rows and part files); return the count."""
    cutoff = timezone.now() - older_than
    stale = list(Upload.objects.filter(status=Upload.Status.RECEIVING, updated_at__lt=cutoff))
    for upload in stale:
        upload_abort(upload=upload)
    return len(stale)
