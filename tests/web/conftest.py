"""What the page tests share: a logged-in member of the north team (``owner`` of tests/conftest.py)."""

from __future__ import annotations

import pytest
from django.test import Client


@pytest.fixture
def member(owner, north_team) -> Client:
    client = Client()
    client.force_login(owner)
    return client
