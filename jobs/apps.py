from django.apps import AppConfig


class JobsConfig(AppConfig):
    name = "jobs"
    verbose_name = "Jobs"

    def ready(self) -> None:
        from pathlib import Path

        from django.conf import settings

        from config.celery import ensure_broker_folders
        from jobs import signals  # noqa: F401 - connects the worker's job recovery to Celery's signals

        ensure_broker_folders()
        # WhiteNoise reads STATIC_ROOT when the web process starts and warns when it is missing.
        Path(settings.STATIC_ROOT).mkdir(parents=True, exist_ok=True)
