"""URLs of the footage checks (included by ``config.urls``)."""

from django.urls import path

from video_ingest import footage_views

urlpatterns = [
    path("studies/<int:study_id>/footage/check/", footage_views.study_footage_check, name="study-footage-check"),
    path("clips/<int:clip_id>/carry-over/", footage_views.clip_carry_over, name="clip-carry-over"),
]
