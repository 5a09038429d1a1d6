"""The perception settings that need the model files: where they are, and whether ``PERCEPTION_DETECTOR`` names
a detector of their manifest.

The check runs when the apps start (``WorkerConfig.ready``), not when the settings are imported: every process
(web, worker, ``manage.py``) still refuses to start with a wrong name, before any job runs, and reading the
settings reads no file. It reads the manifest's JSON only (no onnxruntime): a missing or unreadable manifest is
not reported here, loading the models says what is wrong with it.
"""

from __future__ import annotations

import json
from pathlib import Path

from django.conf import settings

from config.env import SettingError

#: Manifest adapters of the keypoint models (people's pose, vehicles' keypoints), which cannot be the detector.
KEYPOINT_ADAPTERS = ("movenet", "apollo")


def models_dir() -> Path:
    return Path(settings.BASE_DIR) / "models"


def manifest_detectors(models: Path) -> list[str]:
    """The names of the manifest's detectors, sorted; empty when the manifest cannot be read."""
    try:
        manifest = json.loads((models / "manifest.json").read_text())
        return sorted(
            m["name"] for m in manifest["models"] if not str(m.get("adapter", "")).startswith(KEYPOINT_ADAPTERS)
        )
    except (OSError, ValueError, KeyError, TypeError):
        return []


def check_perception_detector(detector: str, models: Path) -> None:
    """Raise :class:`SettingError` naming the variable when ``detector`` is not a detector in ``models``' manifest."""
    detectors = manifest_detectors(models)
    if detectors and detector not in detectors:
        raise SettingError(
            f"PERCEPTION_DETECTOR={detector!r} is not a detector in models/manifest.json; use one of "
            f"{', '.join(detectors)}."
        )
