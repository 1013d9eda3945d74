"""The one table writer of the studies and the bag analysis: CSV written whole or not at all
(no ROS).

A table is a list of rows (column name -> value). :func:`write_table` writes it to a temporary
file in the target's directory and renames that over the target (``os.replace``), so a reader
never sees half a table and a failed run leaves the previous one; :func:`read_table` reads one
back.
"""
from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any, Sequence

__all__ = ['read_table', 'write_table']


def _cell(value: Any, significant_digits: int | None) -> Any:
    """A float with ``significant_digits`` (None: the shortest text that reads back equal),
    NaN as an empty cell; anything else as it is."""
    if not isinstance(value, float):
        return value
    if math.isnan(value):
        return ''
    return repr(value) if significant_digits is None else f'{value:.{significant_digits}g}'


def write_table(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]], *,
                significant_digits: int | None = None) -> Path:
    """Write ``rows`` as CSV with the header ``columns``, atomically (module docstring).

    Args:
        significant_digits: of the floats; None writes each so that it reads back equal.

    Returns:
        ``path``.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f'.{path.name}.{os.getpid()}.partial')
    try:
        with partial.open('w', newline='', encoding='utf-8') as stream:
            writer = csv.DictWriter(stream, fieldnames=list(columns))
            writer.writeheader()
            for row in rows:
                writer.writerow({key: _cell(value, significant_digits)
                                 for key, value in row.items()})
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path


def read_table(path: Path, *, text_columns: Sequence[str] = (),
               integer_columns: Sequence[str] = ()) -> list[dict[str, Any]]:
    """The rows of a table of :func:`write_table`: ``text_columns`` as text, ``integer_columns``
    as ints, every other cell a float (an empty one NaN)."""
    def value(key: str, text: str) -> Any:
        if key in text_columns:
            return text
        if key in integer_columns:
            return int(text)
        return float(text) if text else math.nan

    with path.open(newline='', encoding='utf-8') as stream:
        return [{key: value(key, text) for key, text in row.items()}
                for row in csv.DictReader(stream)]
