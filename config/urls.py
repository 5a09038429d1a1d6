from django.contrib import admin
from django.contrib.auth import views as auth_views
from django.urls import include, path

from accounts import views as account_views
from calibration import views as site_views
from calibration import workbench_views as bench
from jobs import views as job_views
from video_ingest import api as ingest_api
from video_ingest import views as ingest_views
from worker import offsets_views
from worker import views as analysis_views

urlpatterns = [
    path("", site_views.home, name="home"),
    path("login/", account_views.ThrottledLoginView.as_view(), name="login"),
    path("logout/", auth_views.LogoutView.as_view(), name="logout"),
    path("settings/speed-unit/", account_views.speed_unit_view, name="speed-unit"),
    path("admin/", admin.site.urls),
    # Sites and cameras
    path("sites/<int:site_id>/", ingest_views.site_detail, name="site-detail"),
    path("sites/<int:site_id>/cameras/", ingest_views.camera_add, name="camera-add"),
    path("sites/<int:site_id>/plan/", site_views.site_plan_image, name="site-plan"),
    path("sites/import/", bench.site_file_import, name="site-import"),
    path("sites/<int:site_id>/site.json", bench.site_file_download, name="site-file"),
    path("sites/<int:site_id>/plan-image/", bench.site_plan_image_upload, name="site-plan-upload"),
    path("sites/<int:site_id>/plan-rotation/", bench.site_plan_rotation, name="site-plan-rotation"),
    # Calibration workbench
    path("cameras/<int:camera_id>/calibrate/", bench.workbench, name="camera-workbench"),
    path("cameras/<int:camera_id>/frame.jpg", bench.camera_frame_image, name="camera-frame"),
    path("cameras/<int:camera_id>/overlay.png", bench.camera_overlay_image, name="camera-overlay"),
    path("cameras/<int:camera_id>/intrinsics/", bench.camera_intrinsics, name="camera-intrinsics"),
    path("api/cameras/<int:camera_id>/pairs", bench.camera_pairs_api, name="api-camera-pairs"),
    path("api/cameras/<int:camera_id>/rois", bench.camera_rois_api, name="api-camera-rois"),
    path("api/cameras/<int:camera_id>/zones", bench.camera_zones_api, name="api-camera-zones"),
    path("api/cameras/<int:camera_id>/checklist", bench.camera_checklist_api, name="api-camera-checklist"),
    path("api/cameras/<int:camera_id>/plumb-lines", bench.camera_plumb_lines_api, name="api-camera-plumb-lines"),
    path("api/sites/<int:site_id>/plan-scale", bench.site_plan_scale_api, name="api-site-plan-scale"),
    path("api/sites/<int:site_id>/zones", bench.site_zones_api, name="api-site-zones"),
    path("api/zones/<int:zone_id>/", bench.zone_api, name="api-zone"),
    # Studies and clips
    path("sites/<int:site_id>/studies/", ingest_views.study_add, name="study-add"),
    path("studies/<int:study_id>/", ingest_views.study_detail, name="study-detail"),
    path("studies/<int:study_id>/analyse/", analysis_views.study_analyse, name="study-analyse"),
    path("studies/<int:study_id>/offsets/apply/", offsets_views.study_offsets_apply_view, name="study-offsets-apply"),
    path("studies/<int:study_id>/offsets/drift/", offsets_views.study_drift_view, name="study-clip-drift"),
    path("clips/<int:clip_id>/thumbnail/", ingest_views.clip_thumbnail, name="clip-thumbnail"),
    path("clips/<int:clip_id>/file/", ingest_views.clip_file, name="clip-file"),
    path("clips/<int:clip_id>/delete/", ingest_views.clip_remove, name="clip-delete"),
    # Jobs
    path("jobs/", job_views.job_list, name="job-list"),
    path("jobs/<int:job_id>/", job_views.job_detail, name="job-detail"),
    path("jobs/<int:job_id>/retry/", job_views.job_retry_view, name="job-retry"),
    # JSON API (login required; 401 JSON otherwise)
    path("api/studies/<int:study_id>/uploads/", ingest_api.uploads_start, name="api-upload-start"),
    path("api/uploads/<uuid:upload_id>/", ingest_api.upload_detail, name="api-upload"),
    path("api/uploads/<uuid:upload_id>/chunk", ingest_api.upload_chunk, name="api-upload-chunk"),
    path("api/uploads/<uuid:upload_id>/complete", ingest_api.upload_finish, name="api-upload-complete"),
    path("api/studies/<int:study_id>/clips/", ingest_api.study_clips, name="api-study-clips"),
    path("api/studies/<int:study_id>/jobs/", ingest_api.study_jobs_api, name="api-study-jobs"),
    path("api/jobs/<int:job_id>/", job_views.job_api, name="api-job"),
    path("api/jobs/<int:job_id>/retry/", job_views.job_retry_view, name="api-job-retry"),
    path("", include("conflicts.urls")),
    path("", include("video_ingest.footage_urls")),
]
