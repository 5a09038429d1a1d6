"""The fingerprint of a stage's inputs: the SHA-256 of their JSON.

A stage stores the fingerprint of what its output was made from and re-uses that output while the fingerprint
is the same, so the bytes hashed for a given input must never change: stored fingerprints in existing databases
decide whether a stage runs again (``tests/services/test_fingerprints.py`` pins each stage's value).
"""

from __future__ import annotations

import hashlib
import json


def fingerprint_of(payload: object) -> str:
    """SHA-256 (hex) of ``payload`` as JSON with sorted keys; a value JSON cannot hold is written as its ``str``.

    The four stages built this with their own options, and each gives the same bytes here: the detection stage's
    call had no ``default`` (which is only ever called for a value that call refused with a TypeError, so
    every payload it hashed is written the same), and the evidence's had no ``sort_keys`` (its payload is a
    flat list of strings and numbers, with no object whose keys could be sorted).
    """
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()
