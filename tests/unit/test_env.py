"""Settings helpers: typed parsing that fails loudly, database URLs, the generated secret."""

from __future__ import annotations

import stat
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
