"""Load the demo study (user ``demo``); its clips, rendered from a ground-truth scene at the first run
(docs/demo-scene.md), are validated by the running worker."""

from __future__ import annotations

from typing import Any

from django.core.management.base import BaseCommand, CommandParser

from video_ingest.demo import ADMIN_USERNAME, DEMO_PASSWORD, DEMO_USERNAME, demo_admin_create, demo_load


class Command(BaseCommand):
    help = ("Create the demo team, user, calibrated site and study with three clips rendered from a "
            "ground-truth scene (idempotent; the first run renders them, about a minute).")

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument(
            "--with-admin", action="store_true",
            help=f"Also create the superuser {ADMIN_USERNAME} (local demo machines only).",
        )

    def handle(self, *args: Any, **options: Any) -> None:
        result = demo_load()
        if options["with_admin"]:
            demo_admin_create()
        verb = "Created" if result.created else "Found existing"
        self.stdout.write(
            f"{verb} demo study {result.study.pk} ({result.study}); "
            f"{len(result.jobs)} validation jobs. Log in as {DEMO_USERNAME} / {DEMO_PASSWORD}."
        )
