"""Cells that a spreadsheet opens as text, never as a formula (CSV formula injection, OWASP's rule).

A CSV cell that starts with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return is read by Excel,
LibreOffice and Google Sheets as a formula: a zone called ``=HYPERLINK(...)`` or a review note
``=cmd|' /C calc'!A0`` would run on the agency's machine. Every CSV that leaves the system for a person
(the web downloads and the command-line outputs) passes its text cells through :func:`neutral_cell`,
which puts a single quote in front of such a cell — the quote shows in the cell, so the reader sees
the text exactly and knows it was escaped.

Numbers are left as they are: a negative speed ``-1.2500`` or an id ``-3`` is a number to the
spreadsheet, not a formula, so a cell that parses as a finite or infinite float whole is not touched
(``-1.5``, ``+2``, ``-inf``). Numeric columns of a table are never looked at.

The files the analysis keeps for itself (and reads back) are written without this: the escaping is
for spreadsheets, and a stored name must read back as it was.

Two more things a spreadsheet does to a CSV it opens, and what the downloads do about them:

* **Ids read as dates.** A conflict id is ``<first track>-<second track>-<frame>``: ``11-5-14`` opens as
  5 Nov 2014 in US-style Excel (14 May 2011 or 11 May 2014 elsewhere), and ``1-2-70`` as a 1970 date; the
  id is lost. A download writes each conflict id as :func:`text_id` renders it, ``C11-5-14``: a letter in
  front, which no spreadsheet (nor ``dateutil``, nor pandas) reads as a date or a number. The stored files
  and the database keep the id itself; the ``C`` is the download's.
* **Encoding.** Excel opens a CSV without a byte-order mark in the machine's legacy code page, so
  ``Café Zone`` becomes ``CafÃ© Zone``; every CSV download starts with :data:`BOM` (UTF-8's byte-order mark,
  which Excel, LibreOffice, pandas and Python's ``utf-8-sig`` read and drop).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Iterator

import pandas as pd

#: The first characters that make a spreadsheet evaluate a cell (OWASP "CSV Injection").
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")
#: UTF-8's byte-order mark, the first character of every CSV download.
BOM = "\ufeff"
#: What a download puts in front of a conflict id (:func:`text_id`).
ID_PREFIX = "C"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def neutral_cell(value: object) -> object:
    """``value`` with a ``'`` in front when it is text a spreadsheet would run as a formula; else as it is."""
    if isinstance(value, str) and value.startswith(FORMULA_STARTS) and not _is_number(value):
        return "'" + value
    return value


def text_id(value: object, prefix: str = ID_PREFIX) -> object:
    """A conflict id as a download writes it, ``prefix`` + the id (``1-2-70`` → ``C1-2-70``), so that a
    spreadsheet keeps it as text; a missing value (None, NaN, ``""``) as it is."""
    if value is None or value == "" or (isinstance(value, float) and value != value):
        return value
    return f"{prefix}{value}"


def spreadsheet_safe(table: pd.DataFrame) -> pd.DataFrame:
    """A copy of ``table`` whose text cells (object and string columns) are :func:`neutral_cell`; the
    column names too. Numeric columns, the index and missing values are unchanged."""
    safe = table.copy()
    for column in safe.columns:
        if not (pd.api.types.is_object_dtype(safe[column]) or pd.api.types.is_string_dtype(safe[column])):
            continue
        safe[column] = safe[column].map(neutral_cell, na_action="ignore")
    safe.columns = [neutral_cell(c) for c in safe.columns]
    return safe


def safe_csv_chunks(lines: Iterable[str], chunk_chars: int = 1 << 16) -> Iterator[str]:
    """Re-write CSV text (an iterable of its lines, e.g. an open file) with every cell :func:`neutral_cell`.

    For a stored CSV that is streamed to a person as it is (the trajectories file): rows are read and
    written one by one and handed on in pieces of about ``chunk_chars`` characters, so a file of any
    length streams in constant memory. Lines end in ``\\n``.
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    for row in csv.reader(lines):
        writer.writerow([neutral_cell(cell) for cell in row])
        if out.tell() >= chunk_chars:
            yield out.getvalue()
            out.seek(0)
            out.truncate()
    if out.tell():
        yield out.getvalue()
