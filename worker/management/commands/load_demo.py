"""Load the demo study (user ``demo``); its clips, rendered from a ground-truth scene at the first run
(docs/demo-scene.md), are validated by the running worker."""

from __future__ import annotations

from typing import Any

from django.core.management.base import BaseCommand, CommandParser

from worker.demo import ADMIN_USERNAME, DEMO_PASSWORD, DEMO_USERNAME, demo_admin_create, demo_analyse, demo_load


class Command(BaseCommand):
    help = (
        "Create the demo team, user, calibrated site and study with three clips rendered from a "
        "ground-truth scene (idempotent; the first run renders them, about a minute)."
    )

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument(
            "--with-admin",
            action="store_true",
            help=f"Also create the superuser {ADMIN_USERNAME} (local demo machines only).",
        )
        parser.add_argument(
            "--analyse",
            action="store_true",
            help="Validate the clips now and queue the demo's analysis for the worker (unless it ran already).",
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
        if options["analyse"]:
            job = demo_analyse(result.study)
            self.stdout.write(
                f"Queued the analysis (job {job.pk}); the worker runs it."
                if job is not None
                else "The demo study's analysis ran already (press Analyse on its page to run it again)."
            )
