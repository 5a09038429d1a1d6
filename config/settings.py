"""Django settings, all read from the environment through ``config.env``.

Embedded defaults (no variables set) give a working single machine: SQLite in ``var/``, Celery on
kombu's filesystem transport in ``var/broker/``, media in ``var/media/``, and a secret key created
on first run in ``var/secret_key`` (outside git). Set ``DATABASE_URL`` and ``CELERY_BROKER_URL``
for PostgreSQL and Redis; the same code runs on both.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from config.env import (
    SettingError,
    env_bool,
    env_float,
    env_int,
    env_list,
    env_str,
    load_or_create_secret,
    parse_database_url,
)

BASE_DIR = Path(__file__).resolve().parent.parent
VAR_DIR = Path(env_str("APP_VAR_DIR", str(BASE_DIR / "var"))).resolve()
# What the app writes (database, broker, media, evidence of people, the secret key) is readable by its own
# user only: folders 0700, files 0600, whatever the shell's umask was. APP_UMASK=027 lets a group read it
# (e.g. a backup user); the web and worker processes must run as the same user (compose: "app").
_umask = env_str("APP_UMASK", "077")
if not (len(_umask) <= 4 and all(c in "01234567" for c in _umask) and _umask):
    raise SettingError(f"APP_UMASK={_umask!r} is not an octal umask such as 077 or 027.")
APP_UMASK = int(_umask, 8)
os.umask(APP_UMASK)  # folders are created when the apps start (jobs/apps.py), not when settings are read
# Django chmods uploaded files itself (0644 by default): follow the umask instead.
FILE_UPLOAD_PERMISSIONS = 0o666 & ~APP_UMASK
FILE_UPLOAD_DIRECTORY_PERMISSIONS = 0o777 & ~APP_UMASK

DEBUG = env_bool("DJANGO_DEBUG", False)
SECRET_KEY = env_str("DJANGO_SECRET_KEY", "") or load_or_create_secret(VAR_DIR / "secret_key")
ALLOWED_HOSTS = env_list("DJANGO_ALLOWED_HOSTS", ["localhost", "127.0.0.1", "[::1]"])
CSRF_TRUSTED_ORIGINS = env_list("DJANGO_CSRF_TRUSTED_ORIGINS", [])

INSTALLED_APPS = [
    "django.contrib.admin",
    "django.contrib.auth",
    "django.contrib.contenttypes",
    "django.contrib.sessions",
    "django.contrib.messages",
    "django.contrib.staticfiles",
    "accounts",
    "calibration",
    "jobs",
    "video_ingest",
    "conflicts",
    "worker",
]

MIDDLEWARE = [
    "django.middleware.security.SecurityMiddleware",
    "config.security_headers.SecurityHeaders",
    "whitenoise.middleware.WhiteNoiseMiddleware",
    "django.contrib.sessions.middleware.SessionMiddleware",
    "django.middleware.common.CommonMiddleware",
    "django.middleware.csrf.CsrfViewMiddleware",
    "django.contrib.auth.middleware.AuthenticationMiddleware",
    "accounts.middleware.LoginRequiredEverywhere",
    "django.contrib.messages.middleware.MessageMiddleware",
    "django.middleware.clickjacking.XFrameOptionsMiddleware",
]

# --- On a network (README "Deployment") -------------------------------------------------------
# DJANGO_HTTPS=1: the app is reached over HTTPS (directly or through a TLS-terminating proxy): cookies only
# over HTTPS, HTTP redirected to HTTPS, and HSTS. DJANGO_BEHIND_PROXY=1: trust the proxy's
# X-Forwarded-Proto header for "is this request HTTPS" (only when the proxy sets it and nothing else can reach
# the app). With both, `manage.py check --deploy` is clean.
HTTPS = env_bool("DJANGO_HTTPS", False)
SESSION_COOKIE_SECURE = CSRF_COOKIE_SECURE = HTTPS
SECURE_SSL_REDIRECT = HTTPS and env_bool("DJANGO_SSL_REDIRECT", True)
SECURE_HSTS_SECONDS = env_int("DJANGO_HSTS_SECONDS", 31_536_000, minimum=0) if HTTPS else 0
SECURE_HSTS_INCLUDE_SUBDOMAINS = env_bool("DJANGO_HSTS_INCLUDE_SUBDOMAINS", True)
SECURE_HSTS_PRELOAD = env_bool("DJANGO_HSTS_PRELOAD", True)
BEHIND_PROXY = env_bool("DJANGO_BEHIND_PROXY", False)  # also: the log-in throttle's client address
if BEHIND_PROXY:
    SECURE_PROXY_SSL_HEADER = ("HTTP_X_FORWARDED_PROTO", "https")
SESSION_COOKIE_HTTPONLY = True  # the pages' scripts read only the CSRF cookie
SESSION_COOKIE_SAMESITE = CSRF_COOKIE_SAMESITE = "Lax"
X_FRAME_OPTIONS = "DENY"
# The app's own scripts only (no inline script, no eval); styles inline for plotly.js; media, images and
# fetches from the app itself (blob: for the evidence player and plot downloads). config/security_headers.py.
CONTENT_SECURITY_POLICY = env_str(
    "DJANGO_CONTENT_SECURITY_POLICY",
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "media-src 'self' blob:; font-src 'self' data:; connect-src 'self'; object-src 'none'; base-uri 'self'; "
    "form-action 'self'; frame-ancestors 'none'",
)
PERMISSIONS_POLICY = "camera=(), microphone=(), geolocation=(), payment=(), usb=()"

ROOT_URLCONF = "config.urls"
WSGI_APPLICATION = "config.wsgi.application"

TEMPLATES = [
    {
        "BACKEND": "django.template.backends.django.DjangoTemplates",
        "DIRS": [BASE_DIR / "templates"],
        "APP_DIRS": True,
        "OPTIONS": {
            "context_processors": [
                "django.template.context_processors.request",
                "django.contrib.auth.context_processors.auth",
                "django.contrib.messages.context_processors.messages",
            ],
        },
    },
]

_database_url = env_str("DATABASE_URL", "")
_database: dict[str, Any] = (
    parse_database_url(_database_url).as_django()
    if _database_url
    else {"ENGINE": "django.db.backends.sqlite3", "NAME": str(VAR_DIR / "db.sqlite3"), "OPTIONS": {}}
)
if _database["ENGINE"].endswith("sqlite3"):
    # Wait for the worker's write lock instead of failing with "database is locked", and take
    # it at the start of each transaction so two writers never deadlock on an upgrade.
    _database["OPTIONS"].update({"timeout": 30, "transaction_mode": "IMMEDIATE"})
    # Tests share their database with a real worker process, so it must be a file, not :memory:.
    _database["TEST"] = {"NAME": env_str("DJANGO_TEST_DB", str(VAR_DIR / "test-db.sqlite3"))}
DATABASES = {"default": _database}
DEFAULT_AUTO_FIELD = "django.db.models.BigAutoField"

AUTH_PASSWORD_VALIDATORS = [
    {"NAME": "django.contrib.auth.password_validation.MinimumLengthValidator"},
]
MESSAGE_STORAGE = "config.messages.BoundedMessageStorage"  # each flash message cut to 1,000 characters
LOGIN_URL = "login"
LOGIN_REDIRECT_URL = "home"
LOGOUT_REDIRECT_URL = "login"

LANGUAGE_CODE = "en-us"
TIME_ZONE = env_str("TIME_ZONE", "UTC")
USE_I18N = False
USE_TZ = True
# One date format on every page ("10 Mar 2026", "10 Mar 2026 07:30"): config/formats/en/formats.py.
FORMAT_MODULE_PATH = ["config.formats"]
DATE_FORMAT = "j M Y"
DATETIME_FORMAT = "j M Y H:i"

STATIC_URL = "static/"
STATICFILES_DIRS = [BASE_DIR / "static"]
STATIC_ROOT = VAR_DIR / "static"
# Serve static files straight from static/ (no collectstatic step needed on one machine).
WHITENOISE_USE_FINDERS = True  # STATIC_ROOT is created when the apps start (jobs/apps.py)

_media_storage = env_str("MEDIA_STORAGE", "local")
if _media_storage == "local":
    _default_storage: dict[str, object] = {"BACKEND": "django.core.files.storage.FileSystemStorage"}
elif _media_storage == "s3":
    # MinIO or any S3-compatible store; credentials come from AWS_ACCESS_KEY_ID/AWS_SECRET_ACCESS_KEY.
    _default_storage = {
        "BACKEND": "storages.backends.s3.S3Storage",
        "OPTIONS": {
            "bucket_name": env_str("MEDIA_S3_BUCKET", "conflicts-media"),
            "endpoint_url": env_str("MEDIA_S3_ENDPOINT_URL", "") or None,
            "file_overwrite": False,
        },
    }
else:
    raise SettingError(f"MEDIA_STORAGE={_media_storage!r}: use 'local' or 's3'.")
STORAGES = {
    "default": _default_storage,
    "staticfiles": {"BACKEND": "django.contrib.staticfiles.storage.StaticFilesStorage"},
}
# Media are never served as public URLs: every file goes through a view that checks the team.
MEDIA_URL = "/media/"
MEDIA_ROOT = Path(env_str("MEDIA_ROOT", str(VAR_DIR / "media"))).resolve()
# Chunked uploads are assembled here before they become clips; it must be on the same
# filesystem as MEDIA_ROOT so the final move is a rename, not a copy of several GB.
UPLOAD_PARTIAL_DIR = MEDIA_ROOT / "partial-uploads"
# The results pages' local, memory-mapped copy of each study's trajectories (conflicts/results_files.py): a cache,
# rebuilt from the stored trajectories file when missing.
RESULTS_CACHE_DIR = Path(env_str("RESULTS_CACHE_DIR", str(VAR_DIR / "cache" / "results"))).resolve()
UPLOAD_CHUNK_BYTES = env_int("UPLOAD_CHUNK_BYTES", 8 * 1024 * 1024, minimum=64 * 1024)
UPLOAD_MAX_BYTES = env_int("UPLOAD_MAX_BYTES", 64 * 1024**3, minimum=1)
# Clips whose frame rate differs from the study's other clips by more than this are rejected.
CLIP_FPS_TOLERANCE = env_float("CLIP_FPS_TOLERANCE", 0.05, minimum=0.0)

# --- Celery -------------------------------------------------------------------------------
BROKER_DIR = VAR_DIR / "broker"
CELERY_BROKER_URL = env_str("CELERY_BROKER_URL", "filesystem://")
if CELERY_BROKER_URL.startswith("filesystem://"):
    CELERY_BROKER_TRANSPORT_OPTIONS: dict[str, object] = {
        "data_folder_in": str(BROKER_DIR / "queue"),
        "data_folder_out": str(BROKER_DIR / "queue"),
        "control_folder": str(BROKER_DIR / "control"),
        # An idle worker looks for a new task this often (kombu's default is 1 s): each hand-over between the
        # analysis's stages waited up to a second for it (docs/benchmarks.md, end to end); listing one folder
        # five times a second costs nothing measurable.
        "polling_interval": env_float("CELERY_POLLING_INTERVAL", 0.2, minimum=0.01),
    }
else:
    CELERY_BROKER_TRANSPORT_OPTIONS = {
        # A task that is not acknowledged within this time is redelivered (acks_late).
        "visibility_timeout": env_int("CELERY_VISIBILITY_TIMEOUT", 3600, minimum=60),
    }
# Jobs: a running job's worker touches its heartbeat every JOB_HEARTBEAT_SECONDS; a job whose
# heartbeat is older than JOB_STALL_SECONDS is taken to have lost its worker (killed, machine
# gone) and is queued again, up to JOB_MAX_ATTEMPTS runs in all (jobs/services.py).
JOB_HEARTBEAT_SECONDS = env_float("JOB_HEARTBEAT_SECONDS", 10.0, minimum=0.1)
JOB_STALL_SECONDS = env_float("JOB_STALL_SECONDS", 60.0, minimum=1.0)
JOB_MAX_ATTEMPTS = env_int("JOB_MAX_ATTEMPTS", 3, minimum=1)
JOB_RECOVERY_INTERVAL_SECONDS = env_float("JOB_RECOVERY_INTERVAL_SECONDS", 30.0, minimum=0.5)
# Detection of a clip longer than this many frames is split into chunks of it, each its own job, so
# the chunks of one long clip run in parallel on every worker there is (5 min at 15 fps).
DETECTION_CHUNK_FRAMES = env_int("DETECTION_CHUNK_FRAMES", 4500, minimum=10)
# Perception (docs/perception.md): the road-user detector (a manifest name in models/), the grid of
# overlapping tiles it also runs on ("COLUMNSxROWS", or "off"), whether it still runs on the whole
# frame as well, and onnxruntime's intra-op threads per worker process (0 = the machine's cores
# divided by the worker's --concurrency, set when a Celery worker starts: config/celery.py). Keep
# the defaults in step with core.perception's PipelineConfig; a change of detector or tiling
# re-runs detection (the stage's fingerprint).
# The detector is checked against models/manifest.json when the apps start (worker/perception_settings.py).
PERCEPTION_DETECTOR = env_str("PERCEPTION_DETECTOR", "nanodet-int8").strip()
# Detector input pixels per view for a model that takes any size (0: the model's own input size, 416²).
PERCEPTION_DETECTOR_PIXELS = env_int("PERCEPTION_DETECTOR_PIXELS", 0, minimum=0)
if 0 < PERCEPTION_DETECTOR_PIXELS < 32 * 32:
    raise SettingError(f"PERCEPTION_DETECTOR_PIXELS={PERCEPTION_DETECTOR_PIXELS} is below 32² = 1024; use 0 or more.")
_tiles = env_str("PERCEPTION_TILES", "2x1").strip().lower().replace("×", "x")
if _tiles in ("", "off", "none", "1x1"):
    PERCEPTION_TILES: tuple[int, int] | None = None
elif len(_grid := _tiles.split("x")) == 2 and all(p.strip().isdigit() and 1 <= int(p) <= 8 for p in _grid):
    PERCEPTION_TILES = (int(_grid[0]), int(_grid[1]))
else:
    raise SettingError(f"PERCEPTION_TILES={_tiles!r} is not COLUMNSxROWS with 1–8 each (e.g. 3x2), or off.")
PERCEPTION_TILE_OVERLAP = env_float("PERCEPTION_TILE_OVERLAP", 0.2, minimum=0.0)
if PERCEPTION_TILE_OVERLAP >= 0.9:
    raise SettingError(f"PERCEPTION_TILE_OVERLAP={PERCEPTION_TILE_OVERLAP} must be below 0.9 (a share of a tile).")
PERCEPTION_TILE_WHOLE = env_bool("PERCEPTION_TILE_WHOLE", False)
# A fisheye camera with a ground calibration and ROIs: detect on virtual perspective views of the ROI instead
# (docs/perception.md, *Fisheye: virtual perspective views*): people 0.15 → 0.63 for 5 × the fisheye's CPU time.
PERCEPTION_FISHEYE_VIEWS = env_bool("PERCEPTION_FISHEYE_VIEWS", False)
# Skip a tile (or view) on frames where nothing in it moved, nothing was detected in it for a second and it ran
# less than a second ago (docs/perception.md, *Motion gating*): the same detections on busy footage, 2.4-3.3 x
# fewer model runs on a quiet night; off by default (busy footage pays 0.5-1 % for it and gains nothing).
PERCEPTION_MOTION_GATE = env_bool("PERCEPTION_MOTION_GATE", False)
PERCEPTION_THREADS = env_int("PERCEPTION_THREADS", 0, minimum=0)
# Fusion and tracking of a long recording runs in chunks of this many seconds, each extended by the
# overlap into the next and stitched there; with more than one chunk, each is its own job.
TRACKING_CHUNK_SECONDS = env_float("TRACKING_CHUNK_SECONDS", 300.0, minimum=10.0)
TRACKING_OVERLAP_SECONDS = env_float("TRACKING_OVERLAP_SECONDS", 10.0, minimum=2.0)
# The analysis's last stage renders the video evidence of this many conflicts (serious first, then
# by min TTC); any other conflict's is rendered when its page is first opened. 3, not 20 (issue 17): the
# evidence of 18 conflicts cost more than the detection.
EVIDENCE_AUTO_CONFLICTS = env_int("EVIDENCE_AUTO_CONFLICTS", 3, minimum=0)
# Job state lives in the Job table, not in a result backend.
CELERY_TASK_IGNORE_RESULT = True
CELERY_TASK_ACKS_LATE = True
CELERY_TASK_REJECT_ON_WORKER_LOST = True
CELERY_WORKER_PREFETCH_MULTIPLIER = 1
CELERY_TASK_ALWAYS_EAGER = False
CELERY_BROKER_CONNECTION_RETRY_ON_STARTUP = True

LOGGING = {
    "version": 1,
    "disable_existing_loggers": False,
    "handlers": {"console": {"class": "logging.StreamHandler"}},
    "root": {"handlers": ["console"], "level": env_str("LOG_LEVEL", "INFO")},
}
