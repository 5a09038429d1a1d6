from django.contrib import admin

from jobs.models import Job


@admin.register(Job)
class JobAdmin(admin.ModelAdmin):
    list_display = ["id", "kind", "subject", "state", "progress", "stage", "created_at", "finished_at"]
    list_filter = ["kind", "state", "site"]
    readonly_fields = ["celery_task_id", "attempts", "created_at", "started_at", "heartbeat_at", "finished_at"]
