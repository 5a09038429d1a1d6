"""URLs of the review and reporting pages (included at the root by config/urls.py)."""

from django.urls import include, path

from conflicts import (
    before_after_views,
    count_views,
    crossing_views,
    evidence_views,
    export_views,
    movement_views,
    review_views,
    site_count_views,
    views,
)

urlpatterns = [
    path("vendor/plotly.min.js", views.plotly_js, name="vendor-plotly"),
    path("studies/<int:study_id>/results/", views.study_results, name="study-results"),
    path("studies/<int:study_id>/results/overview.json", views.study_results_data, name="study-results-data"),
    path("studies/<int:study_id>/conflicts/", views.conflict_table, name="conflict-table"),
    path("studies/<int:study_id>/conflicts/review/", review_views.conflict_bulk_review, name="conflict-bulk-review"),
    path("studies/<int:study_id>/tracks/<path:track_id>/", views.track_detail, name="track-detail"),
    path("studies/<int:study_id>/summary/", views.study_summary_view, name="study-summary"),
    path("studies/<int:study_id>/report/", views.study_report, name="study-report"),
    path("studies/<int:study_id>/counts/", count_views.study_counts_view, name="study-counts"),
    path("studies/<int:study_id>/counts.csv", count_views.export_counts_csv, name="export-counts"),
    path("studies/<int:study_id>/crossings/", crossing_views.study_crossings_view, name="study-crossings"),
    path("studies/<int:study_id>/crossings.csv", crossing_views.export_crossings_csv, name="export-crossings"),
    path("studies/<int:study_id>/counts-summary.csv", count_views.export_counts_summary, name="export-counts-summary"),
    path(
        "studies/<int:study_id>/conflict-breakdown.csv",
        count_views.export_conflict_breakdown,
        name="export-conflict-breakdown",
    ),
    path("studies/<int:study_id>/conflict-rates.csv", count_views.export_conflict_rates, name="export-conflict-rates"),
    path("studies/<int:study_id>/conflicts.csv", export_views.export_conflicts_csv, name="export-conflicts"),
    path("studies/<int:study_id>/ssam-conflicts.csv", export_views.export_ssam_csv, name="export-ssam"),
    path("studies/<int:study_id>/trajectories.csv", export_views.export_trajectories_csv, name="export-trajectories"),
    path("studies/<int:study_id>/summary.csv", export_views.export_summary_csv, name="export-summary"),
    path(
        "studies/<int:study_id>/traffic-intelligence.sqlite",
        export_views.export_traffic_intelligence,
        name="export-traffic-intelligence",
    ),
    path("conflicts/<int:conflict_pk>/", views.conflict_detail, name="conflict-detail"),
    path("conflicts/<int:conflict_pk>/review/", review_views.conflict_review_view, name="conflict-review"),
    path("reviews/<int:decision_pk>/undo/", review_views.review_undo_view, name="review-undo"),
    path("reviews/<int:decision_pk>/dismiss/", views.unmatched_review_dismiss, name="review-dismiss"),
    path("conflicts/<int:conflict_pk>/evidence/", evidence_views.conflict_evidence_request, name="conflict-evidence"),
    path("sites/<int:site_id>/movements/", movement_views.site_movements_view, name="site-movements"),
    path("sites/<int:site_id>/movements.json", movement_views.site_movements_file, name="site-movements-file"),
    path("sites/<int:site_id>/counts/", site_count_views.site_counts_view, name="site-counts"),
    path("sites/<int:site_id>/counts.csv", site_count_views.export_site_counts, name="export-site-counts"),
    path(
        "sites/<int:site_id>/time-of-day.csv",
        site_count_views.export_site_time_of_day,
        name="export-site-time-of-day",
    ),
    path("sites/<int:site_id>/crossings/", crossing_views.site_crossings_view, name="site-crossings"),
    path("sites/<int:site_id>/before-after/", before_after_views.site_before_after, name="site-before-after"),
    path(
        "sites/<int:site_id>/before-after.csv", before_after_views.site_before_after_csv, name="site-before-after-csv"
    ),
    path("movements/<int:movement_id>/", movement_views.site_movement_edit, name="site-movement-edit"),
    path("evidence/<int:evidence_pk>/video.webm", evidence_views.evidence_file, name="evidence-file"),
    path("", include("conflicts.behaviour_urls")),
]
