"""The pure core: pixels → detections → plan points → tracks → measures, on numpy; no Django, no Celery.

``geometry`` (camera models, homographies) · ``perception`` (pixels → detections) · ``fusion`` (detections →
plan points) · ``tracking`` (plan points → tracks; the trajectories format) · ``measures`` (tracks →
interactions → conflicts) · ``evidence`` (annotated video of a conflict); ``classes`` is the one table of
road-user classes, ``fingerprint`` the hash of a stage's inputs. ``tests/unit/test_pure_core.py``
keeps it free of frameworks and of the Django apps above it.
"""
