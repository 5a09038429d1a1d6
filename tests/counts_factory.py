"""A demo-like analysed study for the counts tests: the demo's four-leg intersection, its true road users.

The demo study films the simulation's intersection (``simulation.layout``: four approaches ``EB``, ``NB``,
``WB``, ``SB``, four crosswalks); here its site gets the same zones and a plain plan image, and its
trajectories file is the simulation's true trajectories of a short study (seconds instead of the demo's
minute of video rendering and tracking). The real measures stage then analyses it, counts included.
"""

from __future__ import annotations

import io

import cv2
import numpy as np
from django.core.files.base import ContentFile

from calibration.services import zone_save
from conflicts.models import StudyResults
from core.tracking.trajectories import write_trajectories
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from simulation.agents import simulate
from simulation.generate import truth_frame
from simulation.layout import default_layout
from worker.stages.measures import study_conflicts

#: 800 × 800 px = 80 × 80 m around the intersection's centre, north up (the simulation's plan frame).
PIXEL_TO_PLAN = [[0.1, 0.0, -40.0], [0.0, -0.1, 40.0], [0.0, 0.0, 1.0]]


def _plan_png() -> bytes:
    image = np.full((800, 800, 3), 215, dtype=np.uint8)
    cv2.rectangle(image, (0, 300), (800, 500), (95, 95, 95), -1)  # the east-west road, y = -10..10 m
    cv2.rectangle(image, (300, 0), (500, 800), (95, 95, 95), -1)  # the north-south road
    return cv2.imencode(".png", image)[1].tobytes()


def demo_like_trajectories(*, seconds: float = 120.0, seed: int = 21) -> bytes:
    """The true trajectories (design.md CSV) of ``seconds`` of the simulated intersection."""
    population = simulate(
        np.random.default_rng(seed), duration_s=seconds, fps=10.0, vehicle_rate_per_lane=0.08, pedestrian_rate=0.15
    )
    buffer = io.StringIO()
    write_trajectories(truth_frame(population), buffer)
    return buffer.getvalue().encode()


def demo_like_site(site) -> None:
    """The demo intersection's zones and a plan image with its scale on ``site``."""
    site.plan_image.save("plan.png", ContentFile(_plan_png()), save=False)
    site.plan_pixel_to_plan = PIXEL_TO_PLAN
    site.save()
    for zone in default_layout().zones:
        zone_save(site=site, name=zone["name"], kind=zone["kind"], polygon=zone["polygon"])


def analyse_demo_like(study, *, seconds: float = 120.0) -> Job:
    """Give ``study`` the demo-like site and trajectories and run the real measures stage on them."""
    demo_like_site(study.site)
    results, _ = StudyResults.objects.get_or_create(study=study, defaults={"tracking_fingerprint": "truth"})
    results.trajectories.save("trajectories.csv", ContentFile(demo_like_trajectories(seconds=seconds)), save=True)
    job = job_create(kind=Job.Kind.CONFLICTS_STUDY, site=study.site, study=study, subject=f"{study}: conflicts")
    run_job(job_id=job.pk, service=study_conflicts)
    job.refresh_from_db()
    return job
