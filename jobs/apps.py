from django.apps import AppConfig


class JobsConfig(AppConfig):
    name = "jobs"
    verbose_name = "Jobs"

    def ready(self) -> None:
        from config.celery import ensure_broker_folders
        from jobs import signals  # noqa: F401 - connects the worker's job recovery to Celery's signals

        ensure_broker_folders()
