"""URLs of the pedestrians' pages (included by conflicts/urls.py)."""

from django.urls import path

from conflicts import activity_views

urlpatterns = [
    path("studies/<int:study_id>/pedestrians/", activity_views.study_activity_view, name="study-activity"),
    path("sites/<int:site_id>/activity/", activity_views.site_activity_view, name="site-activity"),
]
