"""Import clips from a folder (footage on a disk) into a study and queue their validation."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from django.core.exceptions import ValidationError
from django.core.management.base import BaseCommand, CommandError, CommandParser

from calibration.models import Camera
from jobs.models import Job
from video_ingest.models import Study
from video_ingest.services import clips_import_folder


class Command(BaseCommand):
    help = (
        "Import every video file of FOLDER into a study. Each file goes to the camera whose name "
        "appears in the file name, or to --camera for all files. Validation jobs are queued for "
        "the worker, or run here with --now."
    )

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("folder", type=Path)
        parser.add_argument("--study", type=int, required=True, help="Study id.")
        parser.add_argument("--camera", help="Camera name for every file in the folder.")
        parser.add_argument("--move", action="store_true", help="Move the files instead of copying.")
        parser.add_argument("--now", action="store_true", help="Validate in this process, not on a worker.")

    def handle(self, *args: Any, **options: Any) -> None:
        study = Study.objects.select_related("site").filter(pk=options["study"]).first()
        if study is None:
            raise CommandError(f"There is no study {options['study']}.")
        camera_for_file = self.camera_chooser(study, options["camera"])
        try:
            imported = clips_import_folder(
                study=study,
                folder=options["folder"],
                camera_for_file=camera_for_file,
                copy=not options["move"],
                enqueue=not options["now"],
            )
        except ValidationError as exc:
            raise CommandError(" ".join(exc.messages)) from exc
        for clip, job in imported:
            self.stdout.write(
                f"imported {clip.original_name} as clip {clip.pk} (camera {clip.camera.name}), job {job.pk}"
            )
        if options["now"]:
            self.validate_here([job for _clip, job in imported])

    def camera_chooser(self, study: Study, name: str | None) -> Callable[[Path], Camera | None]:
        """Which camera a file goes to: the camera ``name`` for every file, or the one whose name is in the file's."""
        cameras = list(Camera.objects.filter(site=study.site))
        if name:
            chosen = next((c for c in cameras if c.name == name), None)
            if chosen is None:
                names = ", ".join(c.name for c in cameras) or "none"
                raise CommandError(f"{study.site.name} has no camera {name!r} (it has: {names}).")
            return lambda _path: chosen

        def camera_in_file_name(path: Path) -> Camera | None:
            matches = [c for c in cameras if c.name.lower() in path.name.lower()]
            if len(matches) != 1:
                self.stderr.write(f"skipped {path.name}: no single camera name in the file name")
                return None
            return matches[0]

        return camera_in_file_name

    def validate_here(self, jobs: list[Job]) -> None:
        """``--now``: run each validation job in this process, as the worker's task would."""
        from jobs.runner import run_job
        from video_ingest.services import clip_validate

        for job in jobs:
            run_job(job_id=job.pk, service=clip_validate)  # what the worker's task runs
            job.refresh_from_db()
            self.stdout.write(f"job {job.pk}: {job.state} {job.error}")
