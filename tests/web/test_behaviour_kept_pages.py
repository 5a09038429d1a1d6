"""The site page links to the site's crossing hot spots and activity map; the crossings and activity pages say
when they had to compute a study's results from its stored trajectories (an analysis that did not keep them)."""

from __future__ import annotations

import pytest

from conflicts.models import StudyCrossings
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests.crossings_factory import crossing_study
from worker.stages.measures import study_conflicts

pytestmark = pytest.mark.django_db
NOTICE = "computed now from the stored trajectories"


def test_the_site_page_links_to_its_crossing_hot_spots_and_activity_map(member, site) -> None:
    html = member.get(f"/sites/{site.pk}/").content.decode()
    assert f'href="/sites/{site.pk}/crossings/" id="site-crossings-link"' in html
    assert f'href="/sites/{site.pk}/activity/" id="site-activity-link"' in html
    assert member.get(f"/sites/{site.pk}/crossings/").status_code == 200
    assert member.get(f"/sites/{site.pk}/activity/").status_code == 200


@pytest.mark.parametrize("page", ["/studies/{study}/crossings/", "/studies/{study}/pedestrians/"])
def test_a_study_page_says_it_computed_an_older_analysis_now_and_then_reads_it(member, study, page) -> None:
    crossing_study(study)  # an analysis stored before the measures stage kept crossings and activity
    url = page.format(study=study.pk)
    first = member.get(url)
    assert first.status_code == 200 and first.context["computed_now"] is True
    assert NOTICE in first.content.decode()
    again = member.get(url)
    assert again.context["computed_now"] is False and NOTICE not in again.content.decode()


@pytest.mark.parametrize("page", ["/sites/{site}/crossings/", "/sites/{site}/activity/"])
def test_the_site_pages_name_the_studies_computed_now(member, site, study, page) -> None:
    crossing_study(study)
    url = page.format(site=site.pk)
    html = member.get(url).content.decode()
    assert f"{study.name}: {NOTICE}" in html
    assert NOTICE not in member.get(url).content.decode()


def test_after_the_measures_stage_no_page_computes_anything(member, site, study) -> None:
    crossing_study(study)
    job = job_create(kind=Job.Kind.CONFLICTS_STUDY, site=site, study=study, subject="conflicts")
    run_job(job_id=job.pk, service=study_conflicts)
    assert StudyCrossings.objects.filter(study=study).exists()  # kept by the stage, before any page asked
    for url in (f"/studies/{study.pk}/crossings/", f"/studies/{study.pk}/pedestrians/",
                f"/sites/{site.pk}/crossings/", f"/sites/{site.pk}/activity/"):  # fmt: skip
        response = member.get(url)
        assert response.status_code == 200, url
        assert NOTICE not in response.content.decode(), url
