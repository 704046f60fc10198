"""Tables as the command line prints them: aligned text, or CSV (NaN as an empty cell)."""

from __future__ import annotations

import csv
import io
import math


def aligned(head: list[str], body: list[list[str]]) -> str:
    """Rows of strings as left-aligned columns two spaces apart (no trailing blanks)."""
    widths = [max(len(r[i]) for r in [head, *body]) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=False)).rstrip() for r in [head, *body])


def format_csv(columns, rows) -> str:
    """The rows as CSV under a header of ``columns``; a NaN is an empty cell."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([[("" if isinstance(c, float) and math.isnan(c) else c) for c in row] for row in rows])
    return text.getvalue()
