from django import template

from jobs.models import Job
from jobs.services import job_can_retry

register = template.Library()


@register.filter
def can_retry(job: Job) -> bool:
    """True for a failed job, or a running one whose worker stopped reporting."""
    return job_can_retry(job)
