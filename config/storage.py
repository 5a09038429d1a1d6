"""Where clip bytes live: moving assembled uploads into media storage and back out for decoding."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from django.core.files import File
from django.core.files.storage import FileSystemStorage, default_storage
from django.db.models.fields.files import FieldFile


def store_file(*, source: Path, name: str, move: bool) -> str:
    """Put ``source`` into media storage under ``name``; return the stored name.

    On local storage a move is a rename (instant for multi-GB clips on the same filesystem).
    """
    if isinstance(default_storage, FileSystemStorage):
        stored = default_storage.get_available_name(name)
        target = Path(default_storage.path(stored))
        target.parent.mkdir(parents=True, exist_ok=True)
        if move:
            shutil.move(source, target)  # a rename on the same filesystem, a copy across them
        else:
            shutil.copyfile(source, target)
        return stored
    with open(source, "rb") as handle:
        stored = default_storage.save(name, File(handle))
    if move:
        source.unlink()
    return stored


def delete_stored(name: str | None) -> None:
    """Delete a stored file if present; a missing file is not an error (idempotent cleanup)."""
    if name and default_storage.exists(name):
        default_storage.delete(name)


@contextmanager
def local_path(field: FieldFile) -> Iterator[Path]:
    """A local filesystem path for a stored file (a temporary copy when storage is remote)."""
    name = field.name or ""
    if isinstance(default_storage, FileSystemStorage):
        yield Path(default_storage.path(name))
        return
    with tempfile.NamedTemporaryFile(suffix=Path(name).suffix) as tmp:
        with default_storage.open(name, "rb") as remote:
            shutil.copyfileobj(remote, tmp, length=8 * 1024 * 1024)
        tmp.flush()
        yield Path(tmp.name)
