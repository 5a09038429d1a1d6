"""Settings helpers: typed parsing that fails loudly, database URLs, the generated secret."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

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
from worker.perception_settings import check_perception_detector, manifest_detectors, models_dir

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        ("1", True),
        ("true", True),
        ("YES", True),
        ("on", True),
        ("0", False),
        ("false", False),
        ("No", False),
        ("off", False),
        ("", False),
    ],
)
def test_booleans_are_parsed_in_their_usual_spellings(raw: str, expected: bool) -> None:
    assert env_bool("FLAG", not expected, environ={"FLAG": raw}) is expected


def test_a_missing_variable_gives_the_default() -> None:
    assert env_bool("FLAG", True, environ={}) is True
    assert env_int("N", 7, environ={}) == 7
    assert env_float("X", 0.5, environ={}) == 0.5
    assert env_str("S", "d", environ={}) == "d"
    assert env_list("L", ["a"], environ={}) == ["a"]


@pytest.mark.parametrize(
    ("helper", "raw", "words"),
    [
        (lambda e: env_bool("FLAG", False, environ=e), "maybe", "not a boolean"),
        (lambda e: env_int("FLAG", 0, environ=e), "ten", "not an integer"),
        (lambda e: env_int("FLAG", 0, minimum=1, environ=e), "0", "below the minimum"),
        (lambda e: env_float("FLAG", 0.0, environ=e), "fast", "not a number"),
        (lambda e: env_float("FLAG", 0.0, environ=e), "nan", "finite"),
        (lambda e: env_float("FLAG", 0.0, minimum=0.0, environ=e), "-1", "below the minimum"),
    ],
)
def test_a_bad_value_fails_loudly_naming_the_variable(helper, raw: str, words: str) -> None:
    with pytest.raises(SettingError, match=words) as error:
        helper({"FLAG": raw})
    assert "FLAG" in str(error.value)


def test_lists_are_comma_separated_and_blank_items_dropped() -> None:
    assert env_list("HOSTS", [], environ={"HOSTS": "a.example, b.example,,"}) == ["a.example", "b.example"]


def test_a_postgresql_url_gives_every_connection_part() -> None:
    config = parse_database_url("postgresql://traffic:s%40cret@db.local:5433/conflicts?sslmode=require")
    assert config.engine == "django.db.backends.postgresql"
    assert (config.user, config.password, config.host, config.port, config.name) == (
        "traffic",
        "s@cret",
        "db.local",
        "5433",
        "conflicts",
    )
    assert config.as_django()["OPTIONS"] == {"sslmode": "require"}


def test_an_absolute_sqlite_url_keeps_its_leading_slash() -> None:
    config = parse_database_url("sqlite:////srv/data/db.sqlite3")
    assert config.engine == "django.db.backends.sqlite3"
    assert config.name == "/srv/data/db.sqlite3"


@pytest.mark.parametrize(
    ("url", "words"),
    [("mysql://u@h/db", "not supported"), ("postgresql://u@h/", "no database name"), ("sqlite://", "file path")],
)
def test_an_unusable_database_url_is_refused_with_an_example(url: str, words: str) -> None:
    with pytest.raises(SettingError, match=words):
        parse_database_url(url)


def test_the_secret_is_created_once_private_and_then_reused(tmp_path: Path) -> None:
    path = tmp_path / "var" / "secret_key"
    first = load_or_create_secret(path)
    assert len(first) >= 50
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_or_create_secret(path) == first


def _manifest(folder: Path, adapters: dict[str, str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    models = [{"name": name, "adapter": adapter} for name, adapter in adapters.items()]
    (folder / "manifest.json").write_text(json.dumps({"models": models}))
    return folder


def test_a_detector_not_in_the_manifest_is_refused_naming_the_variable_and_the_choices(tmp_path: Path) -> None:
    models = _manifest(tmp_path, {"nanodet": "nanodet", "centernet": "centernet", "movenet": "movenet_singlepose"})
    check_perception_detector("nanodet", models)
    with pytest.raises(SettingError, match=r"PERCEPTION_DETECTOR='yolo' is not a detector .* centernet, nanodet\.$"):
        check_perception_detector("yolo", models)
    with pytest.raises(SettingError, match="PERCEPTION_DETECTOR='movenet'"):
        check_perception_detector("movenet", models)  # a pose model is not a detector


def test_the_shipped_manifest_has_the_default_detector_and_no_manifest_is_left_to_the_model_loader(
    tmp_path: Path,
) -> None:
    check_perception_detector("nanodet-int8", models_dir())
    assert "movenet-lightning" not in manifest_detectors(models_dir())
    check_perception_detector("anything", tmp_path)  # no manifest here: loading the models says so


def _python(code: str, tmp_path: Path, **env: str) -> subprocess.CompletedProcess[str]:
    variables = {k: v for k, v in os.environ.items() if not k.startswith(("DJANGO_", "APP_", "PERCEPTION_"))}
    variables.update(DJANGO_SETTINGS_MODULE="config.settings", APP_VAR_DIR=str(tmp_path / "var"), **env)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, env=variables, capture_output=True, text=True, timeout=120
    )


def test_reading_the_settings_reads_no_manifest_and_makes_no_folder(tmp_path: Path) -> None:
    code = "from config import settings; print(settings.PERCEPTION_DETECTOR, settings.RESULTS_CACHE_DIR)"
    done = _python(
        code, tmp_path, DJANGO_SECRET_KEY="x" * 50, PERCEPTION_DETECTOR="nope", RESULTS_CACHE_DIR=str(tmp_path / "rc")
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["nope", str(tmp_path / "rc")]
    assert not (tmp_path / "var").exists()
    assert not (tmp_path / "rc").exists()


def test_a_wrong_detector_stops_the_app_at_start_with_the_variables_name(tmp_path: Path) -> None:
    done = _python("import django; django.setup()", tmp_path, DJANGO_SECRET_KEY="x" * 50, PERCEPTION_DETECTOR="nope")
    assert done.returncode != 0
    assert "SettingError: PERCEPTION_DETECTOR='nope' is not a detector in models/manifest.json" in done.stderr


def test_the_static_folder_is_made_when_the_apps_start(tmp_path: Path, settings) -> None:
    from django.apps import apps

    settings.STATIC_ROOT = tmp_path / "static"
    apps.get_app_config("jobs").ready()
    assert (tmp_path / "static").is_dir()
